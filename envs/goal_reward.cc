#include "envs/goal_reward.h"

#include <cmath>
#include <limits>

#include "core/errors.h"

namespace smarl::envs {

float goal_reward(GoalReward kind, const std::vector<Eigen::Vector2f>& targets,
                  const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& agent_grid,
                  const float* actions, float dist2goal, std::vector<Neighbor>& scratch) {
  const int n = static_cast<int>(positions.size());
  const int num_targets = static_cast<int>(targets.size());
  SMARL_CHECK(n >= 1, "goal_reward needs at least one agent");
  SMARL_CHECK(kind != GoalReward::kAssigned || num_targets <= n,
              num_targets << " assigned targets for " << n << " agents");
  float dist_sum = 0.0f, far_sum = 0.0f;
  for (int j = 0; j < num_targets; ++j) {
    float d;
    if (kind == GoalReward::kAssigned) {
      const float dx = targets[j].x() - positions[j].x(), dy = targets[j].y() - positions[j].y();
      d = std::sqrt(dx * dx + dy * dy);
    } else {
      agent_grid.k_nearest(targets[j], 1, std::numeric_limits<float>::infinity(), -1, scratch);
      d = scratch[0].distance;
    }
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
