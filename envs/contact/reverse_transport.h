// ReverseTransport (spec/envs.md §9): N agents inside a hollow 0.6 x 0.6 box push it to a goal
// while the box centre keeps clear of 3 disc obstacles. Real rigid contact in Bullet (agent-box,
// agent-agent, box and agents against the arena walls at +-1.2) replaces VMAS's soft penalty.
//
// Graph (V = N agent nodes, K = N - 1 slots, fully connected): node features F = 20, the same
// global information for each agent i:
//   [p_i (2), v_i (2), box (2), box velocity (2), goal - box (2), in_contact_i,
//    unit vectors box -> obstacle sorted by distance (6), those distances (3)]
// in_contact_i = 1 when agent i is within collision_gap of a wall of the box's interior (the
// reference's threshold could never fire, Q11). Edges [p_i - p_j, v_i - v_j].
// Reward -0.01 D - 0.001 1[D > 0.01], D = |goal - box|. Costs (H = 2):
//   agent     4 (2 r + collision_gap - min_j |p_i - p_j|)
//   obstacle  2 (0.15 - min_k |box - o_k|), the same for every agent (box centre only, Q13)
// then the margin and a clip to [-1, 1].
#pragma once

#include <vector>

#include <Eigen/Core>

#include "envs/contact/contact_config.h"
#include "envs/contact/contact_task.h"
#include "envs/contact/contact_vec_env.h"
#include "envs/contact/planar_world.h"

namespace smarl::envs::contact {

struct ReverseTransportScene {
  Eigen::Vector2f box = Eigen::Vector2f::Zero();
  Eigen::Vector2f box_velocity = Eigen::Vector2f::Zero();
  Eigen::Vector2f goal = Eigen::Vector2f::Zero();
  std::vector<Eigen::Vector2f> agents;            // [N]
  std::vector<Eigen::Vector2f> agent_velocities;  // [N]
  std::vector<Eigen::Vector2f> obstacles;         // [3] disc centres
};

class ReverseTransportTask : public ContactTask {
 public:
  static constexpr float kAgentRadius = 0.03f;
  static constexpr float kBoxInnerHalf = 0.3f;
  static constexpr float kObstacleRadius = 0.15f;
  static constexpr int kNumObstacles = 3;
  static constexpr float kForceScale = 0.5f;  // VMAS's u_multiplier: force = 0.5 u
  static constexpr float kArenaHalf = 1.2f;   // VMAS's x/y_semidim, here rigid walls
  static constexpr float kDist2Goal = 0.01f;
  static constexpr int kNodeDim = 20;

  explicit ReverseTransportTask(const ReverseTransportConfig& config);

  void reset(core::Rng& rng) override;
  float reward() const override;
  void write_cost(float* cost) const override;  // [N,2]
  // The box centre within kDist2Goal (0.01, the reference's dist2goal, spec/envs.md §9) of the
  // goal: where the reward drops its 0.001 "not there" term.
  bool at_goal() const override;
  void step(const float* action) override;  // [N,2]
  void write_graph(const GraphRows& rows) const override;
  RenderScene render() const override;
  PlanarWorld& world() override { return world_; }
  const PlanarWorld& world() const override { return world_; }

  // Replaces the state and restarts the world (what reset does after sampling).
  void set_scene(const ReverseTransportScene& scene);
  // The current state, read back from Bullet.
  ReverseTransportScene scene() const;

 private:
  ReverseTransportConfig config_;
  PlanarWorld world_;
  int box_ = -1;
  std::vector<int> agents_;  // [N] body indices
  Eigen::Vector2f goal_ = Eigen::Vector2f::Zero();
  std::vector<Eigen::Vector2f> obstacles_;
};

class ReverseTransport : public ContactVecEnv {
 public:
  ReverseTransport(const ReverseTransportConfig& config, const EnvBuildOptions& options);
};

}  // namespace smarl::envs::contact
