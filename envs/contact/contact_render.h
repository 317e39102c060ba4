// Drawing helpers shared by the contact envs: their worlds are centred on the origin, and they draw
// wedges, rotated boxes and the reference's tab10 colours.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "envs/render.h"

namespace smarl::envs::contact {

// Shifts a scene drawn in world coordinates [-half, half]^2 into the renderer's [0, 2 half]^2.
void shift_scene(RenderScene& scene, float half);

// Points of a filled disc sector (a wedge) around `center`, for RenderPolygon.
std::vector<Eigen::Vector2f> wedge(const Eigen::Vector2f& center, float radius, float from_angle,
                                   float to_angle);
// The 4 corners of a rectangle of half sizes `half`, rotated by `angle`, at `center`.
std::vector<Eigen::Vector2f> box_corners(const Eigen::Vector2f& center, const Eigen::Vector2f& half,
                                         float angle);

// The tab10 colours the reference's VMAS renders use (C0, C1, ...), by index modulo 10.
Color tab10(int index, double alpha = 1.0);

}  // namespace smarl::envs::contact
