#include "envs/lidar/lidar_envs.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "envs/line_landmarks.h"
#include "envs/node_goal_sampler.h"

namespace smarl::envs::lidar {

std::vector<Rectangle> sample_obstacles(core::Rng& rng, const LidarParams& p, float theta_lo,
                                        float theta_hi) {
  // Centres first, then sizes, then angles, as the reference splits its key.
  std::vector<Rectangle> out(p.num_obstacles);
  for (auto& o : out) {
    const float x = uniform_float(rng, 0.0f, p.area_size);
    const float y = uniform_float(rng, 0.0f, p.area_size);
    o.center = Eigen::Vector2f(x, y);
  }
  for (auto& o : out) {
    o.width = uniform_float(rng, p.obs_len_min, p.obs_len_max);
    o.height = uniform_float(rng, p.obs_len_min, p.obs_len_max);
  }
  for (auto& o : out) o.theta = uniform_float(rng, theta_lo, theta_hi);
  return out;
}

namespace {
constexpr float kPi = static_cast<float>(M_PI);

// p' = p + v dt, v' = v + 10 u dt (old velocity in the position update), then the state clipped to
// x, y in [0, A] and vx, vy in [-0.5, 0.5] (spec §6.1).
void double_integrator(const LidarParams& p, const float* u, float* x) {
  const float vx = x[2], vy = x[3];
  x[0] = std::clamp(x[0] + vx * p.dt, 0.0f, p.area_size);
  x[1] = std::clamp(x[1] + vy * p.dt, 0.0f, p.area_size);
  x[2] = std::clamp(vx + (p.accel_gain * u[0]) * p.dt, -p.max_speed, p.max_speed);
  x[3] = std::clamp(vy + (p.accel_gain * u[1]) * p.dt, -p.max_speed, p.max_speed);
}

// Agents and goals of Target, Spread and BicycleTarget: obstacles, then get_node_goal_rng with
// min_dist 2.2 r (spec §6.1).
NodesAndGoals sample_agents_and_goals(core::Rng& rng, const LidarParams& p,
                                      const std::vector<Rectangle>& obstacles) {
  NodeGoalSampling sampling;
  sampling.num = p.num_agents;
  sampling.side_x = sampling.side_y = p.area_size;
  sampling.min_dist = 2.2f * p.car_radius;
  return sample_nodes_and_goals(rng, sampling, obstacles);
}

LidarScene double_integrator_scene(NodesAndGoals placed, std::vector<Rectangle> obstacles) {
  LidarScene scene;
  for (const auto& q : placed.nodes)
    scene.agents.insert(scene.agents.end(), {q.x(), q.y(), 0.0f, 0.0f});
  scene.goals = std::move(placed.goals);
  scene.targets = scene.goals;
  scene.obstacles = std::move(obstacles);
  return scene;
}

class DoubleIntegratorTask : public LidarTask {
 public:
  int state_dim() const override { return 4; }
  void integrate(const LidarParams& p, const float* u, float* x) const override {
    double_integrator(p, u, x);
  }
  void edge_feature(const float* x, float* out) const override { std::copy(x, x + 4, out); }
};

class TargetTask : public DoubleIntegratorTask {
 public:
  int num_goals(const LidarParams& p) const override { return p.num_agents; }
  GoalSlots goal_slots() const override { return GoalSlots::kAssigned; }
  GoalReward goal_reward() const override { return GoalReward::kAssigned; }
  LidarScene reset(core::Rng& rng, const LidarParams& p) const override {
    auto obstacles = sample_obstacles(rng, p, 0.0f, 2.0f * kPi);
    auto placed = sample_agents_and_goals(rng, p, obstacles);
    return double_integrator_scene(std::move(placed), std::move(obstacles));
  }
};

class SpreadTask : public DoubleIntegratorTask {
 public:
  int num_goals(const LidarParams& p) const override { return p.num_agents; }
  GoalSlots goal_slots() const override { return GoalSlots::kAll; }
  GoalReward goal_reward() const override { return GoalReward::kCoverage; }
  LidarScene reset(core::Rng& rng, const LidarParams& p) const override {
    auto obstacles = sample_obstacles(rng, p, 0.0f, 2.0f * kPi);
    auto placed = sample_agents_and_goals(rng, p, obstacles);
    return double_integrator_scene(std::move(placed), std::move(obstacles));
  }
};

class LineTask : public DoubleIntegratorTask {
 public:
  int num_goals(const LidarParams&) const override { return 2; }
  GoalSlots goal_slots() const override { return GoalSlots::kAll; }
  GoalReward goal_reward() const override { return GoalReward::kCoverage; }

  // Strip width m_d = (n - 2) 6 r along the border for landmark 0 (spec §6.4).
  static float strip(const LidarParams& p) { return (p.num_agents - 2) * 6.0f * p.car_radius; }

  LidarScene reset(core::Rng& rng, const LidarParams& p) const override {
    const int n = p.num_agents;
    const float a = p.area_size;
    // 1. Agents 2r apart, no obstacles yet (the sampled goals are discarded).
    NodeGoalSampling sampling;
    sampling.num = n;
    sampling.side_x = sampling.side_y = a;
    sampling.min_dist = 2.0f * p.car_radius;
    const NodesAndGoals placed = sample_nodes_and_goals(rng, sampling, {});
    // 2. Landmark 0 in one of four strips along the border (a pinwheel around the centre).
    const float md = strip(p);
    const Eigen::Vector2f l0 = sample_strip_landmark(rng, a, md);
    // 3. Landmark 1 at least m_d from landmark 0.
    const Eigen::Vector2f l1 = sample_point_apart(rng, a, l0, md, "LidarLine reset");
    LidarScene scene;
    for (const auto& x : placed.nodes)
      scene.agents.insert(scene.agents.end(), {x.x(), x.y(), 0.0f, 0.0f});
    scene.goals = {l0, l1};
    for (int m = 0; m < n; ++m) {
      scene.targets.push_back(l0 + static_cast<float>(m) * (l1 - l0) / static_cast<float>(n - 1));
    }
    // 4. Obstacles one at a time, clear of every agent and every line point by 1.1 r.
    const float inflate = 1.1f * p.car_radius;
    constexpr int kMaxDraws = 100000;  // the reference has no cap (Q02); we fail with a message
    for (int k = 0; k < p.num_obstacles; ++k) {
      for (int draw = 0;; ++draw) {
        if (draw >= kMaxDraws) {
          std::ostringstream message;
          message << "LidarLine reset could not place obstacle " << k << " of " << p.num_obstacles
                  << " clear of the agents after " << kMaxDraws << " draws; lower num_obstacles";
          throw core::Error(message.str());
        }
        Rectangle o;
        o.center = Eigen::Vector2f(uniform_float(rng, 0.0f, a), uniform_float(rng, 0.0f, a));
        o.width = uniform_float(rng, p.obs_len_min, p.obs_len_max);
        o.height = uniform_float(rng, p.obs_len_min, p.obs_len_max);
        o.theta = uniform_float(rng, 0.0f, kPi);
        bool clear = true;
        for (const auto& x : placed.nodes) clear = clear && !o.inside(x, inflate);
        for (const auto& g : scene.targets) clear = clear && !o.inside(g, inflate);
        if (clear) {
          scene.obstacles.push_back(o);
          break;
        }
      }
    }
    return scene;
  }
};

class BicycleTargetTask : public LidarTask {
 public:
  int state_dim() const override { return 5; }
  int num_goals(const LidarParams& p) const override { return p.num_agents; }
  GoalSlots goal_slots() const override { return GoalSlots::kAssigned; }
  GoalReward goal_reward() const override { return GoalReward::kAssigned; }

  // theta = atan2(s, c); theta' = theta + 10 v u0 dt; x' = x + v cos(theta) dt;
  // y' = y + v sin(theta) dt; v' = v + 10 u1 dt; then x, y in [0, A], v in [-0.5, 0.5] (§6.5).
  void integrate(const LidarParams& p, const float* u, float* x) const override {
    const float theta = std::atan2(x[3], x[2]);
    const float v = x[4];
    const float new_theta = theta + (p.accel_gain * v * u[0]) * p.dt;
    x[0] = std::clamp(x[0] + (v * std::cos(theta)) * p.dt, 0.0f, p.area_size);
    x[1] = std::clamp(x[1] + (v * std::sin(theta)) * p.dt, 0.0f, p.area_size);
    x[2] = std::clamp(std::cos(new_theta), -1.0f, 1.0f);
    x[3] = std::clamp(std::sin(new_theta), -1.0f, 1.0f);
    x[4] = std::clamp(v + (p.accel_gain * u[1]) * p.dt, -p.max_speed, p.max_speed);
  }
  void edge_feature(const float* x, float* out) const override {
    out[0] = x[0];
    out[1] = x[1];
    out[2] = x[4] * x[2];
    out[3] = x[4] * x[3];
  }
  LidarScene reset(core::Rng& rng, const LidarParams& p) const override {
    auto obstacles = sample_obstacles(rng, p, -kPi, kPi);
    auto placed = sample_agents_and_goals(rng, p, obstacles);
    LidarScene scene;
    for (const auto& q : placed.nodes) {
      const float heading = uniform_float(rng, 0.0f, 2.0f * kPi);
      scene.agents.insert(scene.agents.end(),
                          {q.x(), q.y(), std::cos(heading), std::sin(heading), 0.0f});
    }
    scene.goals = std::move(placed.goals);
    scene.targets = scene.goals;
    scene.obstacles = std::move(obstacles);
    return scene;
  }
};
}  // namespace

LidarTarget::LidarTarget(const LidarConfig& config, const EnvBuildOptions& options)
    : LidarVecEnv("LidarTarget", std::make_unique<TargetTask>(), config, options) {}

LidarSpread::LidarSpread(const LidarConfig& config, const EnvBuildOptions& options)
    : LidarVecEnv("LidarSpread", std::make_unique<SpreadTask>(), config, options) {}

LidarLine::LidarLine(const LidarLineConfig& config, const EnvBuildOptions& options)
    : LidarVecEnv("LidarLine", std::make_unique<LineTask>(), config, options) {
  const float side = params().area_size - LineTask::strip(params());
  if (side < 0.0f) {
    std::ostringstream message;
    message << "LidarLine with " << config.num_agents
            << " agents needs area_size >= " << LineTask::strip(params())
            << " (the landmark strip is (n - 2) 6 r wide)";
    throw core::ConfigError("env.area_size", message.str());
  }
}

LidarBicycleTarget::LidarBicycleTarget(const LidarConfig& config, const EnvBuildOptions& options)
    : LidarVecEnv("LidarBicycleTarget", std::make_unique<BicycleTargetTask>(), config, options) {}

}  // namespace smarl::envs::lidar
