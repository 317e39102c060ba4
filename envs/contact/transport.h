// Transport (our design after the paper's MuJoCo Transport task, which the public reference does
// not include): N agents outside a solid square box push it to a goal in an arena with rigid walls
// at +-1, while the agents and the box keep clear of disc obstacles and the agents of each other.
// Bullet simulates every contact (agent-box, agent-agent, box/agents against the walls); the box
// slides and turns. The obstacles are regions, not bodies: entering one costs, it does not block.
//
// Graph: nodes agents [0, N), box N (kObject), goal N + 1 (kGoal), obstacles N + 2 ... (kObstacle);
// node features F = 12: [x, y, vx, vy, sin theta, cos theta, omega, size, agent, box, goal,
// obstacle], size = radius (agent, obstacle), half side (box), 0 (goal); angles 0 except the box's.
// Slots per agent, all active: the N - 1 other agents, the box, the goal, the obstacles; edge
// feature [p_i - p_s, v_i - v_s] (goal and obstacles have v = 0).
// Reward -0.01 D - 0.001 1[D > 0.01], D = |goal - box| (ReverseTransport's). Costs (H = 2):
//   agent     4 (2 r + collision_gap - min_j |p_i - p_j|)
//   obstacle  2 max(r + R_o - min_k |p_i - o_k|, R_o - min_k sd_box(o_k)), sd_box the signed
//             distance from o_k to the box (the box's real extent, unlike ReverseTransport's Q13)
// then the margin and a clip to [-1, 1].
#pragma once

#include <vector>

#include <Eigen/Core>

#include "envs/contact/contact_config.h"
#include "envs/contact/contact_task.h"
#include "envs/contact/contact_vec_env.h"
#include "envs/contact/planar_world.h"

namespace smarl::envs::contact {

struct TransportScene {
  BodyState box;
  Eigen::Vector2f goal = Eigen::Vector2f::Zero();
  std::vector<Eigen::Vector2f> agents;            // [N]
  std::vector<Eigen::Vector2f> agent_velocities;  // [N]
  std::vector<Eigen::Vector2f> obstacles;         // [n_obs] disc centres
};

class TransportTask : public ContactTask {
 public:
  static constexpr float kAgentRadius = 0.05f;
  static constexpr float kForceScale = 0.5f;
  static constexpr float kArenaHalf = 1.0f;
  static constexpr float kDist2Goal = 0.01f;
  static constexpr float kPlacementRadius = 0.55f;  // box start and goal distance from the centre
  static constexpr int kNodeDim = 12;

  explicit TransportTask(const TransportConfig& config);

  void reset(core::Rng& rng) override;
  float reward() const override;
  void write_cost(float* cost) const override;  // [N,2]
  // The box centre within kDist2Goal of the goal: the tolerance under which the reward drops its
  // 0.001 "not there" term (the reference's dist2goal 0.01; spec/envs.md defines no other radius).
  bool at_goal() const override;
  void step(const float* action) override;  // [N,2]
  void write_graph(const GraphRows& rows) const override;
  RenderScene render() const override;
  PlanarWorld& world() override { return world_; }
  const PlanarWorld& world() const override { return world_; }

  void set_scene(const TransportScene& scene);
  TransportScene scene() const;

  // Signed distance from q to the box of scene s (negative inside).
  float box_distance(const TransportScene& s, const Eigen::Vector2f& q) const;

 private:
  TransportConfig config_;
  PlanarWorld world_;
  int box_ = -1;
  std::vector<int> agents_;  // [N]
  Eigen::Vector2f goal_ = Eigen::Vector2f::Zero();
  std::vector<Eigen::Vector2f> obstacles_;
};

class Transport : public ContactVecEnv {
 public:
  Transport(const TransportConfig& config, const EnvBuildOptions& options);
};

}  // namespace smarl::envs::contact
