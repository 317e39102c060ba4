// LidarSwap: the antipodal swap on the LiDAR engine. N double-integrator agents start evenly spaced
// on a circle around the arena centre (a random rotation per episode) and agent i's goal is the
// point opposite its start, so every path crosses the centre and the agents must negotiate it;
// obstacles (num_obstacles, sampled as in LidarTarget) sit in the centre square of side A/3.
// Reward and graph are LidarTarget's (assigned goals).
#pragma once

#include "envs/lidar/lidar_config.h"
#include "envs/lidar/lidar_vec_env.h"

namespace smarl_plugin {

class LidarSwap : public smarl::envs::lidar::LidarVecEnv {
 public:
  LidarSwap(const smarl::envs::lidar::LidarConfig& config,
            const smarl::envs::EnvBuildOptions& options);
};

}  // namespace smarl_plugin
