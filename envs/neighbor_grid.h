// A uniform grid (spatial hash) over a set of 2-D points, for nearest-neighbour queries in O(1)
// expected time per query when the points are spread evenly: agents' neighbours within the
// communication radius, an agent's nearest goals, a goal's nearest agent.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace smarl::envs {

// One neighbour: its index among the grid's points and its Euclidean distance (computed as
// sqrt(dx*dx + dy*dy) in float, as the reference's norm).
struct Neighbor {
  float distance = 0.0f;
  int index = -1;
  // Nearest first; ties go to the lower index, so results never depend on visiting order.
  bool operator<(const Neighbor& other) const {
    return distance < other.distance || (distance == other.distance && index < other.index);
  }
};

class NeighborGrid {
 public:
  // Indexes `points` (kept by reference until the next build). cell_size > 0 is a hint: the grid
  // uses at least this size and grows it so that it holds at most about 2 cells per point.
  void build(const std::vector<Eigen::Vector2f>& points, float cell_size);

  // The k nearest points to q with distance < max_distance (strict), nearest first, skipping the
  // point with index `exclude` (-1: none). Writes at most k entries into out (cleared first).
  void k_nearest(const Eigen::Vector2f& q, int k, float max_distance, int exclude,
                 std::vector<Neighbor>& out) const;

  int size() const { return static_cast<int>(points_ ? points_->size() : 0); }

 private:
  void cell_of(const Eigen::Vector2f& q, int& cx, int& cy) const;

  const std::vector<Eigen::Vector2f>* points_ = nullptr;
  Eigen::Vector2f origin_ = Eigen::Vector2f::Zero();
  float cell_ = 1.0f;
  int nx_ = 1, ny_ = 1;
  std::vector<int> cell_start_;  // [nx*ny + 1] offsets into order_
  std::vector<int> order_;       // point indices sorted by cell, then by index
  std::vector<int> point_cell_;
  std::vector<int> cursor_;
};

// Brute force version of NeighborGrid::k_nearest, the reference for tests.
void brute_force_k_nearest(const std::vector<Eigen::Vector2f>& points, const Eigen::Vector2f& q,
                           int k, float max_distance, int exclude, std::vector<Neighbor>& out);

}  // namespace smarl::envs
