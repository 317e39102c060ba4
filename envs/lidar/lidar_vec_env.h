// The batched engine of the LiDAR env family (spec/envs.md §5-6): B independent envs, each with its
// own Bullet obstacle world, stepped on a thread pool; env i writes row i of every output tensor,
// so results are bitwise the same for every thread count.
//
// Graph layout of one env (V = N + G + N k nodes, k = 8 LiDAR hits, none when n_obs = 0):
//   nodes     agents [0, N), goals [N, N+G), agent i's hits [N+G+i k, N+G+(i+1) k), nearest first
//   features  [state (S), hit, goal, agent] one-hot, absolute coordinates (F = S + 3)
//   slots     per agent, K = Ka + Kg + k:
//             Ka = min(max_neighbors, N-1) other agents with |p_i - p_j| < R_c, nearest first;
//             Kg = 1 (its own goal) or min(G, max_neighbors + 1) goals (all of them, in index
//             order, when G fits; else the nearest, nearest first); k LiDAR hits, active when
//             |p_i - H| < R_c - 0.1. Edge features: feat(agent) - feat(sender), [p - H, 0, 0].
//   masked    slots point at the receiver itself (agent slots) or at their hit node, with zero
//             features (the reference keeps the features of masked edges; nothing reads them).
//
// step() reports reward and cost of the pre-step state (spec §0). done[b] turns true on the step
// that completes max_steps steps since reset: a time limit, not a terminal state, and there is no
// auto-reset (the reference always reports false and relies on fixed-length rollouts of T steps).
#pragma once

#include <memory>
#include <vector>

#include <torch/torch.h>

#include "core/thread_pool.h"
#include "envs/agent_neighbourhood.h"
#include "envs/env_registry.h"
#include "envs/graph_rows.h"
#include "envs/lidar/lidar_config.h"
#include "envs/lidar/lidar_task.h"
#include "envs/vec_env.h"

namespace smarl::envs::lidar {

class LidarVecEnv : public VecEnv {
 public:
  template <int kMin, int kMax>
  LidarVecEnv(std::string id, std::unique_ptr<LidarTask> task,
              const LidarConfigT<kMin, kMax>& config, const EnvBuildOptions& options)
      : LidarVecEnv(std::move(id), std::move(task), resolve(config), options) {}
  LidarVecEnv(std::string id, std::unique_ptr<LidarTask> task, const LidarParams& params,
              const EnvBuildOptions& options);
  ~LidarVecEnv() override;

  const EnvSpec& spec() const override { return spec_; }
  int num_envs() const override { return static_cast<int>(envs_.size()); }
  core::GraphBatch reset(const std::vector<uint64_t>& seeds) override;
  StepResult step(const torch::Tensor& actions) override;  // actions [B,N,2]
  torch::Tensor cost() const override;                     // [B,N,2]
  // [B] float64: the share of the reward points (scene.targets) within the radius (dist2goal or
  // car_radius) of an agent
  // (Spread, Line: the nearest agent) or of their own agent (Target, BicycleTarget).
  torch::Tensor goal_rate(GoalRadius radius) const override;
  // [B,N] float32 for the tasks with an own goal per agent; undefined for the coverage tasks.
  torch::Tensor agent_goal_distance() const override;
  torch::Tensor agent_speed() const override;
  Frame render_frame(int env_index) const override;

  // The graph of the current states of all envs.
  core::GraphBatch graph() const;
  // Replaces env i's scene (hand-built states, goals, reward targets as the task defines them,
  // obstacles) and recomputes its observation; its step counter restarts at 0.
  void set_scene(int env_index, const LidarScene& scene);
  const LidarScene& scene(int env_index) const;
  const LidarParams& params() const { return params_; }
  const LidarTask& task() const { return *task_; }

  // Recasts every agent's LiDAR in every env without changing any state (for timing the ray casts
  // apart from the rest of a step).
  void recast_lidar();

  // LidarConfig -> LidarParams (full_observation sets R_c = 10 x the default area, 15).
  template <int kMin, int kMax>
  static LidarParams resolve(const LidarConfigT<kMin, kMax>& config) {
    LidarParams p;
    p.num_agents = config.num_agents;
    p.num_obstacles = config.num_obstacles;
    p.n_rays = config.n_rays;
    p.area_size = static_cast<float>(config.area_size);
    p.comm_radius = config.full_observation ? 15.0f : static_cast<float>(config.comm_radius);
    p.max_neighbors = config.max_neighbors;
    p.max_steps = config.max_steps;
    p.absolute_positions = config.absolute_positions;
    p.goal_edge_clip = static_cast<float>(config.goal_edge_clip);
    return p;
  }

 private:
  struct Instance;
  // After a new env.scene: the obstacle world and goal grid rebuilt, step 0, observed.
  void start_episode(Instance& env) const;
  void observe(Instance& env) const;
  void cast_lidar(Instance& env) const;
  float reward_of(Instance& env) const;
  void write_cost(const Instance& env, float* cost) const;  // [N,2]
  void write_graph(const Instance& env, const GraphRows& rows) const;

  EnvSpec spec_;
  LidarParams params_;
  std::unique_ptr<LidarTask> task_;
  int state_dim_ = 0, num_goals_ = 0;
  NeighbourhoodLayout layout_;  // agent and goal slots
  int lidar_slots_ = 0;
  std::vector<Eigen::Vector2f> directions_;  // [n_rays] beam directions
  std::vector<int64_t> node_type_row_;       // [V]
  std::vector<std::unique_ptr<Instance>> envs_;
  mutable core::ThreadPool pool_;
};

}  // namespace smarl::envs::lidar
