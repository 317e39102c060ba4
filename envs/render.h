// Draws a 2-D scene into a Frame with Cairo, and writes frames as PNG. Envs describe what to draw
// (RenderScene); this file knows how. Colours follow the reference's render_lidar.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "envs/vec_env.h"

namespace smarl::envs {

struct Color {
  double r = 0.0, g = 0.0, b = 0.0, a = 1.0;
};

inline constexpr Color kObstacleColor{0x8a / 255.0, 0.0, 0.0, 1.0};
inline constexpr Color kAgentColor{0.0, 0x68 / 255.0, 1.0, 1.0};
inline constexpr Color kUnsafeAgentColor{1.0, 0.0, 0.0, 1.0};
inline constexpr Color kGoalColor{0x2f / 255.0, 0xdd / 255.0, 0.0, 1.0};
inline constexpr Color kEdgeColor{0.2, 0.2, 0.2, 0.5};
inline constexpr Color kGoalEdgeColor{0x2f / 255.0, 0xdd / 255.0, 0.0, 0.5};
inline constexpr Color kHitColor{0.1, 0.1, 0.1, 0.9};
inline constexpr Color kHeadingColor{1.0, 0.8, 0.6, 1.0};

struct RenderPolygon {
  std::vector<Eigen::Vector2f> points;
  Color color;
};
struct RenderDisc {
  Eigen::Vector2f center;
  float radius;
  Color color;
  std::string label;  // drawn at the centre when not empty
};
struct RenderSegment {
  Eigen::Vector2f from, to;
  Color color;
};
struct RenderPoint {
  Eigen::Vector2f at;
  Color color;
};

// World coordinates [0, area_size]^2 map onto the image, y up. Drawing order: arena, polygons,
// segments, points, discs, text.
struct RenderScene {
  float area_size = 1.5f;
  int width = 512;  // pixels; even, so that H.264 (yuv420p) accepts the frames
  int height = 512;
  std::vector<RenderPolygon> polygons;
  std::vector<RenderSegment> segments;
  std::vector<RenderPoint> points;
  std::vector<RenderDisc> discs;
  std::string text_top_left, text_top_right;
};

Frame render_scene(const RenderScene& scene);

// The reference's top-right status line: "Unsafe: [0, 2]" for unsafe agents 0 and 2.
std::string unsafe_agents_text(const std::vector<int>& unsafe_agents);

// Writes `frame` as a PNG file; throws core::IoError naming the path on failure.
void write_png(const Frame& frame, const std::string& path);

// Reads a PNG file (any colour type cairo reads), composited over white; throws core::IoError
// naming the path when it cannot be read. Used to check pictures by their pixels.
Frame read_png(const std::string& path);

}  // namespace smarl::envs
