// What makes one LiDAR env differ from another (spec/envs.md §6.2-6.5): its state and dynamics, its
// goal nodes and how agents see them, its reward points and its reset. The batched engine
// (lidar_vec_env.h) owns everything else: LiDAR, neighbours, graph, costs, threads.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/rng.h"
#include "envs/agent_neighbourhood.h"
#include "envs/goal_reward.h"
#include "envs/rectangle.h"

namespace smarl::envs::lidar {

// The resolved parameters of one LiDAR env: the config plus the reference's fixed PARAMS.
struct LidarParams {
  int num_agents = 3;     // N
  int num_obstacles = 3;  // n_obs
  int n_rays = 32;
  float area_size = 1.5f;    // A
  float comm_radius = 0.5f;  // R_c, also the LiDAR range
  int max_neighbors = 16;
  int max_steps = 128;
  bool absolute_positions = true;  // node features' x, y columns (LidarConfigT::absolute_positions)
  float goal_edge_clip = 0.0f;     // LidarConfigT::goal_edge_clip
  float dt = 0.03f;
  float car_radius = 0.05f;  // r
  float obs_len_min = 0.1f;  // obstacle sides ~ U[obs_len_min, obs_len_max)
  float obs_len_max = 0.3f;
  float dist2goal = 0.01f;
  int top_k_rays = 8;      // k: LiDAR hits per agent in the graph and the cost
  float max_speed = 0.5f;  // |vx|, |vy| (double integrator) or |v| (bicycle)
  float accel_gain = 10.0f;
};

// One env's scene: what reset samples and what the dynamics change.
struct LidarScene {
  std::vector<float> agents;             // [N * S] agent states, S = LidarTask::state_dim()
  std::vector<Eigen::Vector2f> goals;    // [G] goal or landmark nodes of the graph
  std::vector<Eigen::Vector2f> targets;  // reward points: goal i of agent i, or points to cover
  std::vector<Rectangle> obstacles;      // [n_obs]
};

class LidarTask {
 public:
  virtual ~LidarTask() = default;
  virtual int state_dim() const = 0;                           // S
  virtual int num_goals(const LidarParams& params) const = 0;  // G
  virtual GoalSlots goal_slots() const = 0;
  virtual GoalReward goal_reward() const = 0;
  virtual LidarScene reset(core::Rng& rng, const LidarParams& params) const = 0;
  // Advances one agent's state [S] in place under its clipped action [2], then clips the state.
  virtual void integrate(const LidarParams& params, const float* action, float* state) const = 0;
  // The 4-D edge feature of a state [S] (state2feat): the state itself for the double
  // integrator, [x, y, v cos, v sin] for the bicycle.
  virtual void edge_feature(const float* state, float* out) const = 0;
};

// Obstacle sampling shared by Target, Spread and BicycleTarget (spec §6.1): centres ~ U[0, A)^2,
// sides ~ U[obs_len_min, obs_len_max)^2, angle ~ U[theta_lo, theta_hi).
std::vector<Rectangle> sample_obstacles(core::Rng& rng, const LidarParams& params, float theta_lo,
                                        float theta_hi);

}  // namespace smarl::envs::lidar
