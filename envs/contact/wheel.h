// Wheel (spec/envs.md §10): 3 agents push a 2 m bar hinged at the origin (Bullet: linear factor 0,
// angular factor z) to a goal angle, while the bar's positive half keeps out of a 30 degree sector
// around the avoid angle. Agent-bar and agent-agent contacts are rigid; the arena has walls at
// +-1.2.
//
// Graph (V = N agent nodes, K = N - 1 slots, fully connected): node features F = 13,
//   [p_i (2), v_i (2), sin theta, cos theta, omega, contact force on i from the bar (2),
//    sin dg, cos dg, sin do, cos do],  dg = angle_diff(theta, goal), do = angle_diff(theta, avoid)
// (the contact force is the solver's impulse over the last Bullet step of the env step).
// Edges [p_i - p_j, v_i - v_j].
// Reward -0.5 (0.1 dg / pi)^2 - 0.005 1[|dg| > 1 degree] (|dg|: the reference's signed test, Q15,
// never penalised negative errors). Costs (H = 2):
//   agent   2 r + collision_gap - min_j |p_i - p_j|
//   sector  (pi/12 - |do|) / pi, the same for every agent
// then the margin and a clip to [-1, 1].
#pragma once

#include <vector>

#include <Eigen/Core>

#include "envs/contact/contact_config.h"
#include "envs/contact/contact_task.h"
#include "envs/contact/contact_vec_env.h"
#include "envs/contact/planar_world.h"

namespace smarl::envs::contact {

struct WheelScene {
  float angle = 0.0f;  // theta, radians
  float angular_velocity = 0.0f;
  float goal = 0.0f;                              // goal angle
  float avoid = 0.0f;                             // centre of the forbidden sector
  std::vector<Eigen::Vector2f> agents;            // [N]
  std::vector<Eigen::Vector2f> agent_velocities;  // [N]
};

class WheelTask : public ContactTask {
 public:
  static constexpr float kAgentRadius = 0.03f;
  static constexpr float kForceScale = 0.6f;  // VMAS's u_multiplier
  static constexpr float kArenaHalf = 1.2f;
  static constexpr float kBarHalfLength = 1.0f;
  static constexpr float kSectorHalfWidth = static_cast<float>(M_PI / 12.0);  // 15 degrees
  // 1 degree: the reward's goal test |dg| > kGoalTolerance, and at_goal's success tolerance.
  static constexpr float kGoalTolerance = static_cast<float>(M_PI) / 180.0f;
  static constexpr int kNodeDim = 13;

  explicit WheelTask(const WheelConfig& config);

  void reset(core::Rng& rng) override;
  float reward() const override;
  void write_cost(float* cost) const override;  // [N,2]
  // The bar within 1 degree of the goal angle (|dg| <= kGoalTolerance): where the reward
  // drops its 0.005 "not there" term (spec/envs.md §10 defines no other tolerance).
  bool at_goal() const override;
  void step(const float* action) override;  // [N,2]
  void write_graph(const GraphRows& rows) const override;
  RenderScene render() const override;
  PlanarWorld& world() override { return world_; }
  const PlanarWorld& world() const override { return world_; }

  void set_scene(const WheelScene& scene);
  WheelScene scene() const;  // angle wrapped to (-pi, pi]

 private:
  WheelConfig config_;
  PlanarWorld world_;
  int bar_ = -1;
  std::vector<int> agents_;  // [N]
  float goal_ = 0.0f, avoid_ = 0.0f;
  std::vector<Eigen::Vector2f> contact_forces_;  // [N]
};

class Wheel : public ContactVecEnv {
 public:
  Wheel(const WheelConfig& config, const EnvBuildOptions& options);
};

}  // namespace smarl::envs::contact
