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

// The distance d_j of target j (0 <= j < G') to the agents: |target_j - p_j| (kAssigned) or
// min_i |target_j - p_i| (kCoverage, through agent_grid). positions [N], indexed by agent_grid;
// scratch: reused between calls.
float goal_distance(GoalReward kind, const std::vector<Eigen::Vector2f>& targets, int j,
                    const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& agent_grid,
                    std::vector<Neighbor>& scratch);

// The share in [0, 1] of the targets [G'] with d_j <= dist2goal: the complement of the reward's
// 1[d_j > dist2goal] term, i.e. the goals with an agent on them (kCoverage) or the agents on their
// own goal (kAssigned, G' = N). This is eval/goal_rate (docs/glossary.md). 1 when G' = 0 (nothing
// left to reach).
double goal_share(GoalReward kind, const std::vector<Eigen::Vector2f>& targets,
                  const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& agent_grid,
                  float dist2goal, std::vector<Neighbor>& scratch);

// reward = -0.01 mean_j d_j - 0.001 mean_j 1[d_j > dist2goal] - 0.0001 mean_i |u_i|^2.
// targets [G'] (no distance terms when empty); positions [N], indexed by agent_grid; actions
// [N * 2], already clipped; scratch: reused between calls.
float goal_reward(GoalReward kind, const std::vector<Eigen::Vector2f>& targets,
                  const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& agent_grid,
                  const float* actions, float dist2goal, std::vector<Neighbor>& scratch);

}  // namespace smarl::envs
