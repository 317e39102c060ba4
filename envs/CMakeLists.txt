add_library(smarl_envs
  builtin_envs.cc
  neighbor_grid.cc
  node_goal_sampler.cc
  obstacle_world.cc
  rectangle.cc
  render.cc
  video.cc
  lidar/lidar_envs.cc
  lidar/lidar_vec_env.cc
)
target_link_libraries(smarl_envs PUBLIC smarl_core smarl_bullet Eigen3::Eigen PkgConfig::CAIRO)
smarl_target_settings(smarl_envs)
