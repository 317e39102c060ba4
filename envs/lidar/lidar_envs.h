// The four LiDAR envs under the reference's names (spec/envs.md §6.2-6.5). Each is the batched
// engine (lidar_vec_env.h) with its task: dynamics, goals, reward and reset (lidar_envs.cc).
#pragma once

#include "envs/env_registry.h"
#include "envs/lidar/lidar_config.h"
#include "envs/lidar/lidar_vec_env.h"

namespace smarl::envs::lidar {

// Double integrator, goal i assigned to agent i, reward on the distance to the own goal.
class LidarTarget : public LidarVecEnv {
 public:
  LidarTarget(const LidarConfig& config, const EnvBuildOptions& options);
};

// Double integrator, N unassigned goals, coverage reward (each goal's nearest agent).
class LidarSpread : public LidarVecEnv {
 public:
  LidarSpread(const LidarConfig& config, const EnvBuildOptions& options);
};

// Double integrator, two landmarks seen by every agent, coverage of N points evenly spaced between
// them. Needs 2 <= N <= 7 (spec Q08).
class LidarLine : public LidarVecEnv {
 public:
  LidarLine(const LidarLineConfig& config, const EnvBuildOptions& options);
};

// Kinematic bicycle [x, y, cos, sin, v] under [steer, acceleration], assigned goals.
class LidarBicycleTarget : public LidarVecEnv {
 public:
  LidarBicycleTarget(const LidarConfig& config, const EnvBuildOptions& options);
};

}  // namespace smarl::envs::lidar
