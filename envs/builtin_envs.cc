#include "envs/builtin_envs.h"

#include "envs/lidar/lidar_envs.h"

namespace smarl::envs {

void register_builtin_envs(EnvRegistry& registry) {
  using namespace lidar;
  registry.add("LidarTarget", make_env_entry<LidarConfig, LidarTarget>(
                                  "LiDAR double integrators, each to its own goal, box obstacles"));
  registry.add("LidarSpread",
               make_env_entry<LidarConfig, LidarSpread>(
                   "LiDAR double integrators covering unassigned goals, box obstacles"));
  registry.add("LidarLine", make_env_entry<LidarLineConfig, LidarLine>(
                                "LiDAR double integrators forming a line between two landmarks"));
  registry.add("LidarBicycleTarget",
               make_env_entry<LidarConfig, LidarBicycleTarget>(
                   "LiDAR kinematic bicycles, each to its own goal, box obstacles"));
}

}  // namespace smarl::envs
