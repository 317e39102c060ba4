// The reward of the LiDAR and MPE tasks (spec/envs.md §0): how far the agents are from the points
// their task asks them to reach, plus a small action penalty.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "envs/neighbor_grid.h"

namespace smarl::envs {

enum class GoalReward {
  kAssigned,  // d_j = |target_j - p_j|: target j belongs to agent j
  kCoverage,  // d_j = min_i |target_j - p_i|
};

// reward = -0.01 mean_j d_j - 0.001 mean_j 1[d_j > dist2goal] - 0.0001 mean_i |u_i|^2.
// targets [G'] (no distance terms when empty); positions [N], indexed by agent_grid; actions
// [N * 2], already clipped; scratch: reused between calls.
float goal_reward(GoalReward kind, const std::vector<Eigen::Vector2f>& targets,
                  const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& agent_grid,
                  const float* actions, float dist2goal, std::vector<Neighbor>& scratch);

}  // namespace smarl::envs
