#include "lidar_swap.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "core/errors.h"
#include "envs/lidar/lidar_task.h"
#include "envs/node_goal_sampler.h"

namespace smarl_plugin {

namespace lidar = smarl::envs::lidar;

namespace {

constexpr float kPi = 3.14159265358979f;

// The circle's radius: 0.4 A, inside the arena with room for the agents' discs.
float circle_radius(const lidar::LidarParams& p) { return 0.4f * p.area_size; }

class SwapTask : public lidar::LidarTask {
 public:
  int state_dim() const override { return 4; }  // x, y, vx, vy
  int num_goals(const lidar::LidarParams& p) const override { return p.num_agents; }
  smarl::envs::GoalSlots goal_slots() const override { return smarl::envs::GoalSlots::kAssigned; }
  smarl::envs::GoalReward goal_reward() const override {
    return smarl::envs::GoalReward::kAssigned;
  }

  lidar::LidarScene reset(smarl::core::Rng& rng, const lidar::LidarParams& p) const override {
    lidar::LidarScene scene;
    // Obstacles in the centre square [A/3, 2A/3]^2: LidarTarget's sampling in a smaller arena.
    lidar::LidarParams centre = p;
    centre.area_size = p.area_size / 3.0f;
    scene.obstacles = lidar::sample_obstacles(rng, centre, 0.0f, 2.0f * kPi);
    for (auto& o : scene.obstacles) o.center.array() += p.area_size / 3.0f;
    const float c = 0.5f * p.area_size, r = circle_radius(p);
    const float rotation = smarl::envs::uniform_float(rng, 0.0f, 2.0f * kPi);
    for (int i = 0; i < p.num_agents; ++i) {
      const float angle = rotation + 2.0f * kPi * static_cast<float>(i) / p.num_agents;
      const Eigen::Vector2f start(c + r * std::cos(angle), c + r * std::sin(angle));
      scene.agents.insert(scene.agents.end(), {start.x(), start.y(), 0.0f, 0.0f});
      scene.goals.push_back(Eigen::Vector2f(2.0f * c, 2.0f * c) - start);
    }
    scene.targets = scene.goals;
    return scene;
  }

  // LidarTarget's double integrator (spec/envs.md §6.1): p' = p + v dt, v' = v + 10 u dt, clipped.
  void integrate(const lidar::LidarParams& p, const float* u, float* x) const override {
    const float vx = x[2], vy = x[3];
    x[0] = std::clamp(x[0] + vx * p.dt, 0.0f, p.area_size);
    x[1] = std::clamp(x[1] + vy * p.dt, 0.0f, p.area_size);
    x[2] = std::clamp(vx + p.accel_gain * u[0] * p.dt, -p.max_speed, p.max_speed);
    x[3] = std::clamp(vy + p.accel_gain * u[1] * p.dt, -p.max_speed, p.max_speed);
  }
  void edge_feature(const float* x, float* out) const override { std::copy(x, x + 4, out); }
};

}  // namespace

LidarSwap::LidarSwap(const lidar::LidarConfig& config, const smarl::envs::EnvBuildOptions& options)
    : LidarVecEnv("LidarSwap", std::make_unique<SwapTask>(), config, options) {
  // Neighbouring starts are 2 r sin(π/N) apart on the circle: they must not overlap.
  const auto& p = params();
  const float spacing = 2.0f * circle_radius(p) * std::sin(kPi / std::max(p.num_agents, 2));
  if (p.num_agents > 1 && spacing < 2.2f * p.car_radius) {
    throw smarl::core::ConfigError(
        "env.num_agents", std::to_string(p.num_agents) + " agents do not fit on the circle of " +
                              "radius 0.4 area_size without overlapping (raise area_size)");
  }
}

}  // namespace smarl_plugin
