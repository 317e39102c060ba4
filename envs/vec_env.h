// The batched environment interface (DESIGN §6). One VecEnv holds B independent envs of one kind;
// reset and step act on all B at once and return tensors with B as the leading axis.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/graph.h"
#include "core/graph_reflection.h"

namespace smarl::envs {

struct EnvSpec {
  std::string id;                       // registry id, e.g. "LidarSpread"
  int num_agents = 0;                   // N
  int num_nodes = 0;                    // V (agents first)
  int num_slots = 0;                    // K neighbour slots per agent
  int node_dim = 0;                     // F
  int edge_dim = 0;                     // E
  int action_dim = 0;                   // A
  int num_costs = 0;                    // H
  int max_steps = 0;                    // T, the episode length
  float dt = 0.0f;
  std::vector<std::string> cost_names;  // H names, e.g. {"agent", "obstacle"}
  // The env's 180° rotation symmetry, if it has one (core/graph_reflection.h): the rotated scene
  // has the reflected graph and evolves as the reflection of the original under reflected actions,
  // with the same rewards and costs. Read by the equivariant actor (algo.equivariant_actor).
  std::optional<core::GraphReflection> point_reflection;
};

struct StepResult {
  core::GraphBatch graph;  // the graph of the new state
  torch::Tensor reward;    // [B] float32, reward of the pre-step state and the action
  torch::Tensor cost;      // [B,N,H] float32, cost of the pre-step state; > 0 means unsafe
  torch::Tensor done;      // [B] bool
};

// An RGB image, row-major, 3 bytes per pixel.
struct Frame {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgb;
};

// The radius within which an agent counts as on a goal (spec/envs.md §0: the reference has no
// success metric; a goal rate states its radius, and both when they differ much).
enum class GoalRadius {
  kReward,  // dist2goal (0.01), the reward's own "at the goal" test
  kAgent,   // the agent's radius (0.05): the agent's disc covers the goal, as a video shows it
};

class VecEnv {
 public:
  virtual ~VecEnv() = default;

  virtual const EnvSpec& spec() const = 0;
  virtual int num_envs() const = 0;

  // Resets env i from seeds[i] (seeds.size() == num_envs()).
  virtual core::GraphBatch reset(const std::vector<uint64_t>& seeds) = 0;
  // actions [B,N,A] float32 in [-1, 1] (clipped if outside).
  virtual StepResult step(const torch::Tensor& actions) = 0;
  // The cost of the current state, [B,N,H] float32 (what step reports for the pre-step state).
  virtual torch::Tensor cost() const = 0;
  // Task completion of the current state, [B] float64 in [0, 1] (eval/goal_rate, docs/glossary.md):
  // the share of goals with an agent within the goal radius (coverage tasks), the share of agents
  // within the radius of their own goal (target tasks), or 1 / 0 for an object at / off its goal
  // (contact tasks). Evaluations read it on the state after the episode's last step.
  virtual torch::Tensor goal_rate(GoalRadius radius) const = 0;
  // Each agent's distance to its own goal in the current state, [B,N] float32, for the tasks that
  // assign one goal to each agent (LidarTarget, LidarBicycleTarget, MPETarget); an undefined
  // tensor for the others. Evaluations read it at every step to say how far from its goal each
  // unsafe agent was when it first broke a constraint (docs/glossary.md).
  virtual torch::Tensor agent_goal_distance() const { return {}; }
  // Each agent's speed |(vx, vy)| in the current state, [B,N] float32, for the envs whose agents
  // carry a planar velocity (the LiDAR and MPE families); an undefined tensor for the others.
  // Evaluations read it at every step to say how fast the agents move, and how fast the unsafe
  // ones moved when they first broke a constraint (docs/glossary.md).
  virtual torch::Tensor agent_speed() const { return {}; }

  virtual Frame render_frame(int env_index) const = 0;
};

}  // namespace smarl::envs
