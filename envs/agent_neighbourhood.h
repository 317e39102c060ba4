// What the LiDAR and MPE engines derive from the agents' positions at every observation, for the
// agent and goal slots of their graphs and for the agent-collision cost: each agent's other agents
// within the sensing radius R_c (nearest first, at most Ka of them), its distance to the nearest
// other agent (capped where the costs that use it saturate), and, where an agent has fewer goal
// slots than there are goals, its nearest goals.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "envs/neighbor_grid.h"

namespace smarl::envs {

enum class GoalSlots {
  kAssigned,  // one slot per agent: its own goal (the Target tasks)
  kAll,       // every goal node, the nearest kept beyond max_neighbors + 1 (Spread, Line, ...)
};

struct NeighbourhoodConfig {
  int num_agents = 0;  // N
  int num_goals = 0;   // G
  GoalSlots goal_slots = GoalSlots::kAll;
  int max_neighbors = 16;
  float comm_radius = 0.5f;  // R_c: a neighbour is strictly closer
  // AgentNeighbours::nearest_agent is capped here, where every cost that reads it saturates.
  float cost_reach = 0.6f;
  // > 0: goal edges' position part p_i - g scaled to at most this norm (direction kept).
  float goal_edge_clip = 0.0f;
};

// One env's neighbour lists, rewritten by NeighbourhoodLayout::update.
struct AgentNeighbours {
  NeighborGrid agent_grid;           // over the positions given to update()
  std::vector<int> neighbor_index;   // [N * Ka], nearest first, -1 past neighbor_count
  std::vector<int> neighbor_count;   // [N]
  std::vector<float> nearest_agent;  // [N], at most cost_reach
  std::vector<int> goal_index;       // [N * Kg], only when Kg < G under GoalSlots::kAll
  std::vector<Neighbor> found;       // scratch
};

// The config of an engine whose params have num_agents, max_neighbors and comm_radius.
template <class Params>
NeighbourhoodConfig neighbourhood_config(const Params& params, int num_goals, GoalSlots goal_slots,
                                         float cost_reach) {
  NeighbourhoodConfig c;
  c.num_agents = params.num_agents;
  c.num_goals = num_goals;
  c.goal_slots = goal_slots;
  c.max_neighbors = params.max_neighbors;
  c.comm_radius = params.comm_radius;
  c.cost_reach = cost_reach;
  return c;
}

class NeighbourhoodLayout {
 public:
  NeighbourhoodLayout() = default;  // no agents; assign a configured layout before use
  explicit NeighbourhoodLayout(const NeighbourhoodConfig& config);

  const NeighbourhoodConfig& config() const { return config_; }
  int agent_slots() const { return agent_slots_; }  // Ka = min(max_neighbors, N - 1)
  // Kg = 1 (GoalSlots::kAssigned) or min(G, max_neighbors + 1).
  int goal_slots() const { return goal_slots_; }

  // positions [N] (agent_grid keeps a reference to them until the next update); goal_grid: over
  // the G goal nodes (read only when goals are picked per agent).
  void update(const std::vector<Eigen::Vector2f>& positions, const NeighborGrid& goal_grid,
              AgentNeighbours& out) const;

  // Fills agent i's first Ka + Kg slots of a graph with E = 4 edge columns and returns Ka + Kg.
  // features [N * 4]: each agent's [x, y, vx, vy] as its edges see it. Agent slots: the neighbours,
  // edge f_i - f_j; unfilled ones masked, pointing at i, features left as they are (zero).
  // Goal slots: always active, sender goal_node_offset + goal, edge [p_i - g, v_i] (p_i - g
  // scaled to norm goal_edge_clip where it is longer and the clip is on).
  // senders, mask: [K] and edges: [K * 4] of agent i's row.
  int write_agent_and_goal_slots(const AgentNeighbours& neighbours, int agent,
                                 const float* features, const std::vector<Eigen::Vector2f>& goals,
                                 int goal_node_offset, int64_t* senders, bool* mask,
                                 float* edges) const;

  // The goal node (in [0, G)) in agent i's goal slot t: its own goal, goal t when all fit, else
  // its t-th nearest.
  int goal_in_slot(const AgentNeighbours& neighbours, int agent, int slot) const;

 private:
  NeighbourhoodConfig config_;
  int agent_slots_ = 0, goal_slots_ = 0;
};

}  // namespace smarl::envs
