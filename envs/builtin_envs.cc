#include "envs/builtin_envs.h"

#include "envs/contact/contact_envs.h"
#include "envs/lidar/lidar_envs.h"
#include "envs/mpe/mpe_envs.h"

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
  registry.add("MPETarget", make_env_entry<mpe::MpeConfig, mpe::MpeTarget>(
                                "MPE double integrators, each to its own goal, disc obstacles"));
  registry.add("MPESpread",
               make_env_entry<mpe::MpeConfig, mpe::MpeSpread>(
                   "MPE double integrators covering unassigned goals, disc obstacles"));
  registry.add("MPEFormation",
               make_env_entry<mpe::MpeFormationConfig, mpe::MpeFormation>(
                   "MPE double integrators spreading on a circle around a landmark"));
  registry.add("MPELine", make_env_entry<mpe::MpeConfig, mpe::MpeLine>(
                              "MPE double integrators forming a line between two landmarks"));
  registry.add("MPECorridor",
               make_env_entry<mpe::MpeCorridorConfig, mpe::MpeCorridor>(
                   "MPE double integrators passing a gap between two discs, then covering goals"));
  registry.add("MPEConnectSpread",
               make_env_entry<mpe::MpeConnectSpreadConfig, mpe::MpeConnectSpread>(
                   "MPE double integrators covering goals while keeping a neighbour in reach"));
  registry.add("Transport", make_env_entry<contact::TransportConfig, contact::Transport>(
                                "Bullet agents pushing a box to a goal past disc obstacles"));
  registry.add("ReverseTransport",
               make_env_entry<contact::ReverseTransportConfig, contact::ReverseTransport>(
                   "Bullet agents inside a hollow box pushing it to a goal past obstacles"));
  registry.add("Wheel", make_env_entry<contact::WheelConfig, contact::Wheel>(
                            "Bullet agents turning a hinged bar to a goal angle past a sector"));
}

}  // namespace smarl::envs
