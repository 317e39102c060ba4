smarl_test_binary(smarl_algos_tests
  action_stream_test.cc
  adam_step_test.cc
  advantage_test.cc
  baselines_test.cc
  dec_ocp_gae_test.cc
  data_parallel_update_test.cc
  dgppo_test.cc
  network_optimizer_test.cc
  ppo_learning_test.cc
  rollout_test.cc
)
target_link_libraries(smarl_algos_tests PRIVATE smarl_algos)
