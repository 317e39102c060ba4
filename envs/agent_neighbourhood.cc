#include "envs/agent_neighbourhood.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace smarl::envs {

NeighbourhoodLayout::NeighbourhoodLayout(const NeighbourhoodConfig& config) : config_(config) {
  SMARL_CHECK(config.num_agents >= 1, "num_agents must be >= 1, got " << config.num_agents);
  agent_slots_ = std::min(config.max_neighbors, config.num_agents - 1);
  goal_slots_ = config.goal_slots == GoalSlots::kAssigned
                    ? 1
                    : std::min(config.num_goals, config.max_neighbors + 1);
}

void NeighbourhoodLayout::update(const std::vector<Eigen::Vector2f>& positions,
                                 const NeighborGrid& goal_grid, AgentNeighbours& out) const {
  const int n = config_.num_agents;
  SMARL_CHECK(static_cast<int>(positions.size()) == n,
              "expected " << n << " agent positions, got " << positions.size());
  const float reach = config_.cost_reach;
  out.agent_grid.build(positions, std::max(config_.comm_radius, reach));
  out.neighbor_index.assign(static_cast<size_t>(n) * agent_slots_, -1);
  out.neighbor_count.assign(n, 0);
  out.nearest_agent.assign(n, reach);
  for (int i = 0; i < n; ++i) {
    out.agent_grid.k_nearest(positions[i], agent_slots_, config_.comm_radius, i, out.found);
    out.neighbor_count[i] = static_cast<int>(out.found.size());
    for (size_t t = 0; t < out.found.size(); ++t) {
      out.neighbor_index[i * agent_slots_ + t] = out.found[t].index;
    }
    if (!out.found.empty()) {
      out.nearest_agent[i] = std::min(out.found[0].distance, reach);
    } else if (n > 1) {
      out.agent_grid.k_nearest(positions[i], 1, reach, i, out.found);
      if (!out.found.empty()) out.nearest_agent[i] = out.found[0].distance;
    }
  }
  if (config_.goal_slots == GoalSlots::kAll && goal_slots_ < config_.num_goals) {
    out.goal_index.assign(static_cast<size_t>(n) * goal_slots_, 0);
    for (int i = 0; i < n; ++i) {
      goal_grid.k_nearest(positions[i], goal_slots_, std::numeric_limits<float>::infinity(), -1,
                          out.found);
      for (int t = 0; t < goal_slots_; ++t)
        out.goal_index[i * goal_slots_ + t] = out.found[t].index;
    }
  }
}

int NeighbourhoodLayout::goal_in_slot(const AgentNeighbours& neighbours, int agent,
                                      int slot) const {
  if (config_.goal_slots == GoalSlots::kAssigned) return agent;
  if (goal_slots_ == config_.num_goals) return slot;
  return neighbours.goal_index[agent * goal_slots_ + slot];
}

int NeighbourhoodLayout::write_agent_and_goal_slots(const AgentNeighbours& neighbours, int agent,
                                                    const float* features,
                                                    const std::vector<Eigen::Vector2f>& goals,
                                                    int goal_node_offset, int64_t* senders,
                                                    bool* mask, float* edges) const {
  constexpr int kEdgeDim = 4;
  const float* fi = &features[agent * kEdgeDim];
  int slot = 0;
  for (int t = 0; t < agent_slots_; ++t, ++slot) {
    const bool valid = t < neighbours.neighbor_count[agent];
    const int j = valid ? neighbours.neighbor_index[agent * agent_slots_ + t] : agent;
    senders[slot] = j;
    mask[slot] = valid;
    if (valid) {
      const float* fj = &features[j * kEdgeDim];
      for (int e = 0; e < kEdgeDim; ++e) edges[slot * kEdgeDim + e] = fi[e] - fj[e];
    }
  }
  for (int t = 0; t < goal_slots_; ++t, ++slot) {
    const int goal = goal_in_slot(neighbours, agent, t);
    senders[slot] = goal_node_offset + goal;
    mask[slot] = true;
    float* e = &edges[slot * kEdgeDim];
    e[0] = fi[0] - goals[goal].x();
    e[1] = fi[1] - goals[goal].y();
    const float clip = config_.goal_edge_clip;
    if (clip > 0.0f) {
      const float norm = std::sqrt(e[0] * e[0] + e[1] * e[1]);
      if (norm > clip) {
        const float scale = clip / norm;
        e[0] *= scale;
        e[1] *= scale;
      }
    }
    e[2] = fi[2];
    e[3] = fi[3];
  }
  return slot;
}

}  // namespace smarl::envs
