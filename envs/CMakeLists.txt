add_library(smarl_envs
  agent_neighbourhood.cc
  batch_buffers.cc
  builtin_envs.cc
  contact/compound_pair_algorithm.cc
  contact/contact_render.cc
  contact/contact_vec_env.cc
  contact/frictionless_contact_solver.cc
  contact/planar_dynamics_world.cc
  contact/planar_world.cc
  contact/reverse_transport.cc
  contact/transport.cc
  contact/wheel.cc
  contact/world_arena.cc
  goal_reward.cc
  line_landmarks.cc
  neighbor_grid.cc
  node_goal_sampler.cc
  obstacle_world.cc
  rectangle.cc
  render.cc
  video.cc
  lidar/lidar_envs.cc
  lidar/lidar_vec_env.cc
  mpe/mpe_envs.cc
  mpe/mpe_sampling.cc
  mpe/mpe_vec_env.cc
)
# The contact pipeline's copies of Bullet's arithmetic must round as Bullet's library does: no
# fused multiply-adds (GCC contracts a * b + c wherever the target has FMA), and the bitwise tests
# against Bullet's own classes check it.
set_source_files_properties(
  contact/compound_pair_algorithm.cc contact/frictionless_contact_solver.cc
  contact/planar_dynamics_world.cc
  PROPERTIES COMPILE_OPTIONS "-ffp-contract=off" SKIP_PRECOMPILE_HEADERS ON)
target_link_libraries(smarl_envs PUBLIC smarl_core smarl::bullet Eigen3::Eigen PkgConfig::CAIRO)
smarl_target_settings(smarl_envs)
