add_library(smarl_test_plugin MODULE ${CMAKE_SOURCE_DIR}/tests/testing/test_plugin.cc)
target_link_libraries(smarl_test_plugin PRIVATE smarl_experiments)
smarl_target_settings(smarl_test_plugin)

configure_file(${CMAKE_SOURCE_DIR}/tests/testing/test_paths.cc.in
               ${CMAKE_BINARY_DIR}/generated/tests/testing/test_paths.cc.pre @ONLY)
file(GENERATE OUTPUT ${CMAKE_BINARY_DIR}/generated/tests/testing/test_paths.cc
     INPUT ${CMAKE_BINARY_DIR}/generated/tests/testing/test_paths.cc.pre)
# The one object that knows this build's paths (tests/testing/test_paths.h).
add_library(smarl_test_paths OBJECT ${CMAKE_BINARY_DIR}/generated/tests/testing/test_paths.cc)
target_link_libraries(smarl_test_paths PRIVATE smarl::torch nlohmann_json::nlohmann_json Eigen3::Eigen)
smarl_target_settings(smarl_test_paths)

smarl_test_binary(smarl_experiments_tests
  all_algorithms_test.cc
  checkpoint_manifest_test.cc
  cli_test.cc
  data_parallel_test.cc
  deployed_policy_test.cc
  episode_metrics_test.cc
  evaluate_run_test.cc
  fault_test.cc
  experiment_spec_test.cc
  learning_test.cc
  module_archive_average_test.cc
  plugin_template_test.cc
  plugin_test.cc
  ${CMAKE_SOURCE_DIR}/tools/plugin_template/lidar_swap.cc
  ${CMAKE_SOURCE_DIR}/tools/plugin_template/pid_lagrangian.cc
  report_numbers_test.cc
  report_test.cc
  report_verdict_test.cc
  run_archive_test.cc
  safety_learning_test.cc
  sweep_test.cc
  trainer_test.cc
)
target_link_libraries(smarl_experiments_tests PRIVATE smarl_experiments)
# plugin_template_test.cc checks the out-of-tree template's sources, compiled in here too.
target_include_directories(smarl_experiments_tests PRIVATE ${CMAKE_SOURCE_DIR}/tools/plugin_template)
add_dependencies(smarl_experiments_tests smarl smarl_test_plugin)
