// The batched engine of the MPE env family (spec/envs.md §7.1): B independent envs stepped on a
// thread pool; env i writes row i of every output tensor, so results are bitwise the same for every
// thread count.
//
// Graph layout of one env (V = N + G + n_obs nodes):
//   nodes     agents [0, N), goals or landmarks [N, N+G), obstacles [N+G, N+G+n_obs)
//   features  [x, y, vx, vy, obstacle, goal, agent] one-hot, absolute coordinates (F = 7)
//   slots     per agent, K = Ka + Kg + Ko:
//             Ka = min(max_neighbors, N-1) other agents with |p_i - p_j| < R_c, nearest first;
//             Kg = 1 (its own goal) or min(G, max_neighbors + 1) goals (all of them, in index
//             order, when G fits; else the nearest, nearest first), always active;
//             Ko = min(n_obs, max_neighbors) obstacles: all of them in index order when they fit
//             (else the nearest, nearest first), active when |p_i - o| < R_c (centre to centre) or
//             always (Corridor, ConnectSpread).
//             Edge features: x_i - x_j, [p_i - g, v_i], [p_i - o, v_i] (E = 4).
//   masked    agent slots point at the receiver itself, obstacle slots at their obstacle (or the
//             receiver when unfilled), all with zero features (the reference keeps the features of
//             masked edges; nothing reads them).
//
// Costs [N, H], H = 2 ("agent collisions", "obs collisions") or 3 (+ "connectivity"), from exact
// disc geometry: h_agent = 2r - min_j |p_i - p_j|, h_obs = r + R_o - min_k |p_i - o_k| (0 without
// obstacles), h_conn = max_i min_j |p_i - p_j| - connect_radius; then the margin of spec §0.
//
// step() reports reward and cost of the pre-step state (spec §0). done[b] turns true on the step
// that completes max_steps steps since reset: a time limit, not a terminal state, and there is no
// auto-reset (the reference always reports false).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/thread_pool.h"
#include "envs/agent_neighbourhood.h"
#include "envs/env_registry.h"
#include "envs/graph_rows.h"
#include "envs/mpe/mpe_task.h"
#include "envs/vec_env.h"

namespace smarl::envs::mpe {

class MpeVecEnv : public VecEnv {
 public:
  MpeVecEnv(std::string id, std::unique_ptr<MpeTask> task, const MpeParams& params,
            const EnvBuildOptions& options);
  ~MpeVecEnv() override;

  const EnvSpec& spec() const override { return spec_; }
  int num_envs() const override { return static_cast<int>(envs_.size()); }
  core::GraphBatch reset(const std::vector<uint64_t>& seeds) override;
  StepResult step(const torch::Tensor& actions) override;  // actions [B,N,2]
  torch::Tensor cost() const override;                     // [B,N,H]
  // [B] float64: the share of the reward points (targets()) within the radius (dist2goal or
  // car_radius) of an agent
  // (coverage tasks: the nearest agent) or of their own agent (MPETarget).
  torch::Tensor goal_rate(GoalRadius radius) const override;
  // [B,N] float32 for the tasks with an own goal per agent; undefined for the coverage tasks.
  torch::Tensor agent_goal_distance() const override;
  torch::Tensor agent_speed() const override;
  Frame render_frame(int env_index) const override;

  // The graph of the current states of all envs.
  core::GraphBatch graph() const;
  // Replaces env i's scene (hand-built agent states, goal nodes, obstacle centres) and recomputes
  // its reward points and observation; its step counter restarts at 0.
  void set_scene(int env_index, const MpeScene& scene);
  const MpeScene& scene(int env_index) const;
  // The reward points of env i [G'], derived from its goal nodes by the task.
  const std::vector<Eigen::Vector2f>& targets(int env_index) const;
  const MpeParams& params() const { return params_; }
  const MpeTask& task() const { return *task_; }

 private:
  struct Instance;
  // After a new env.scene: its static grids and reward points rebuilt, step 0, observed.
  void start_episode(Instance& env) const;
  void observe(Instance& env) const;
  float reward_of(Instance& env) const;
  void write_cost(const Instance& env, float* cost) const;  // [N,H]
  void write_graph(const Instance& env, const GraphRows& rows) const;
  void set_static(Instance& env) const;  // grids of goals and obstacles, reward points

  EnvSpec spec_;
  MpeParams params_;
  std::unique_ptr<MpeTask> task_;
  int num_goals_ = 0;
  NeighbourhoodLayout layout_;  // agent and goal slots
  int obstacle_slots_ = 0;
  std::vector<int64_t> node_type_row_;  // [V]
  std::vector<std::unique_ptr<Instance>> envs_;
  mutable core::ThreadPool pool_;
};

}  // namespace smarl::envs::mpe
