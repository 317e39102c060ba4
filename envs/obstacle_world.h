// The static obstacles of one env as a Bullet collision world, and LiDAR ray casts against it.
//
// Every obstacle is a btBoxShape collision object (the rectangle extruded along z; beams run in the
// z = 0 plane). A LiDAR scan asks Bullet's broadphase (btDbvtBroadphase::aabbTest) for the boxes
// within beam range of the origin, then intersects each beam with each candidate box using Bullet's
// ray-box routine (btRayAabb) in the box's own frame. That narrow phase is exact up to float
// rounding; Bullet's general convex ray test (GJK on a margin-0 box) was measured off by up to 3e-2
// and the triangle-mesh test by 5e-5 near corners, far from the 1e-5 the envs need.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "envs/rectangle.h"

class btCollisionWorld;
class btCollisionObject;

namespace smarl::envs {

class ObstacleWorld {
 public:
  ObstacleWorld();
  ~ObstacleWorld();
  ObstacleWorld(const ObstacleWorld&) = delete;
  ObstacleWorld& operator=(const ObstacleWorld&) = delete;
  ObstacleWorld(ObstacleWorld&&) noexcept;
  ObstacleWorld& operator=(ObstacleWorld&&) noexcept;

  // Replaces every obstacle (one box collision object each).
  void set_obstacles(const std::vector<Rectangle>& obstacles);
  const std::vector<Rectangle>& obstacles() const;

  // Fraction in [0, 1] of the segment from -> to at its first box face, or kNoHit. A start point
  // inside a box gives 0.
  float cast_ray(const Eigen::Vector2f& from, const Eigen::Vector2f& to) const;

  // One LiDAR scan: alphas[m] is the hit fraction of the beam from `origin` to
  // origin + range (directions[m]), or kNoHit. directions: num_beams unit vectors.
  // alphas: [num_beams]. Does not apply the "origin inside an obstacle" rule (see inside_any).
  void scan(const Eigen::Vector2f& origin, float range,
            const std::vector<Eigen::Vector2f>& directions, float* alphas) const;

  // True if p lies strictly inside any obstacle (Rectangle::inside with r = 0).
  bool inside_any(const Eigen::Vector2f& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The reference's beam directions: angle -pi + m 2pi / num_beams, m = 0..num_beams-1.
std::vector<Eigen::Vector2f> lidar_directions(int num_beams);

}  // namespace smarl::envs
