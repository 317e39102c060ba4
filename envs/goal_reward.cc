#include "envs/goal_reward.h"

#include <cmath>
#include <limits>

#include "core/errors.h"

namespace smarl::envs {

namespace {
void check_targets(GoalReward kind, int num_targets, int n) {
  SMARL_CHECK(n >= 1, "goal_reward needs at least one agent");
  SMARL_CHECK(kind != GoalReward::kAssigned || num_targets <= n,
              num_targets << " assigned targets for " << n << " agents");
}
}  // namespace

float goal_distance(GoalReward kind, const std::vector<Eigen::Vector2f>& targets, int j,
                    const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& agent_grid,
                    std::vector<Neighbor>& scratch) {
  if (kind == GoalReward::kAssigned) {
    const float dx = targets[j].x() - positions[j].x(), dy = targets[j].y() - positions[j].y();
    return std::sqrt(dx * dx + dy * dy);
  }
  agent_grid.k_nearest(targets[j], 1, std::numeric_limits<float>::infinity(), -1, scratch);
  return scratch[0].distance;
}

double goal_share(GoalReward kind, const std::vector<Eigen::Vector2f>& targets,
                  const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& agent_grid,
                  float dist2goal, std::vector<Neighbor>& scratch) {
  const int num_targets = static_cast<int>(targets.size());
  check_targets(kind, num_targets, static_cast<int>(positions.size()));
  if (num_targets == 0) return 1.0;
  int reached = 0;
  for (int j = 0; j < num_targets; ++j) {
    // The reward's test, negated: d_j > dist2goal counts as far.
    if (!(goal_distance(kind, targets, j, positions, agent_grid, scratch) > dist2goal)) ++reached;
  }
  return static_cast<double>(reached) / num_targets;
}

float goal_reward(GoalReward kind, const std::vector<Eigen::Vector2f>& targets,
                  const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& agent_grid,
                  const float* actions, float dist2goal, std::vector<Neighbor>& scratch) {
  const int n = static_cast<int>(positions.size());
  const int num_targets = static_cast<int>(targets.size());
  check_targets(kind, num_targets, n);
  float dist_sum = 0.0f, far_sum = 0.0f;
  for (int j = 0; j < num_targets; ++j) {
    const float d = goal_distance(kind, targets, j, positions, agent_grid, scratch);
    dist_sum += d;
    far_sum += d > dist2goal ? 1.0f : 0.0f;
  }
  float action_sum = 0.0f;
  for (int i = 0; i < n; ++i) {
    const float ux = actions[i * 2], uy = actions[i * 2 + 1];
    action_sum += ux * ux + uy * uy;
  }
  float reward = 0.0f;
  if (num_targets > 0) {
    reward -= 0.01f * (dist_sum / num_targets) + 0.001f * (far_sum / num_targets);
  }
  reward -= 0.0001f * (action_sum / n);
  return reward;
}

}  // namespace smarl::envs
