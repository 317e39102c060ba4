smarl_test_binary(smarl_envs_tests
  agent_neighbourhood_test.cc
  contact_env_test.cc
  env_conformance_test.cc
  geometry_test.cc
  lidar_env_test.cc
  mpe_env_test.cc
  planar_world_test.cc
  render_test.cc
  world_arena_test.cc
)
target_link_libraries(smarl_envs_tests PRIVATE smarl_envs)
