// A rectangular obstacle in the plane, with the reference's inside test and its analytic
// segment raytrace (spec/envs.md §4). Bullet does the LiDAR ray casts (envs/obstacle_world.h); the
// analytic raytrace here is the reference formula, kept for checks and tests.
#pragma once

#include <array>

#include <Eigen/Core>

namespace smarl::envs {

// The beam fraction that means "no hit" (spec Q03): a finite sentinel, so a missed beam's hit point
// lies about 1e6 beam lengths away instead of at infinity.
inline constexpr float kNoHit = 1e6f;

struct Rectangle {
  Eigen::Vector2f center = Eigen::Vector2f::Zero();
  float width = 0.0f;   // along the local x axis
  float height = 0.0f;  // along the local y axis
  float theta = 0.0f;   // counter-clockwise rotation, radians

  // P0..P3: local (+w/2,+h/2), (-w/2,+h/2), (-w/2,-h/2), (+w/2,-h/2), rotated and translated.
  std::array<Eigen::Vector2f, 4> corners() const;

  // True if q lies inside the rectangle inflated by a disc of radius r (strict inequalities).
  bool inside(const Eigen::Vector2f& q, float r) const;

  // The smallest alpha in [0, 1] with s + alpha (e - s) on an edge, or kNoHit (reference formula).
  float raytrace(const Eigen::Vector2f& s, const Eigen::Vector2f& e) const;
};

}  // namespace smarl::envs
