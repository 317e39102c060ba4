// The plugin's entry point: `smarl --plugin libsmarl_plugin_template.so ...` calls it once, before
// the command runs, to add this library's algorithm and env to smarl's registries.
#include "algos/algo_registry.h"
#include "envs/env_registry.h"
#include "experiments/registries.h"
#include "lidar_swap.h"
#include "pid_lagrangian.h"

extern "C" void smarl_register(smarl::Registries& registries) {
  registries.algos.add("pid_lagrangian",
                       smarl::algos::make_algo_entry<smarl_plugin::PidLagrangianConfig,
                                                     smarl_plugin::PidLagrangian>(
                           "PID-Lagrangian PPO: one multiplier set by a PID controller on the "
                           "episode cost against a cost limit (plugin template)"));
  registries.envs.add("LidarSwap",
                      smarl::envs::make_env_entry<smarl::envs::lidar::LidarConfig,
                                                  smarl_plugin::LidarSwap>(
                          "LiDAR antipodal swap: agents on a circle cross to the opposite point "
                          "(plugin template)"));
}
