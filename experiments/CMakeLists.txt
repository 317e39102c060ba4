add_library(smarl_experiments
  child_process.cc
  episode_metrics.cc
  evaluate.cc
  evaluate_run.cc
  experiment_spec.cc
  local_ranks.cc
  rank_sync.cc
  registries.cc
  report.cc
  report_verdict.cc
  run_folder.cc
  sweep_runner.cc
  trainer.cc
)
target_link_libraries(smarl_experiments PUBLIC smarl_core smarl_models smarl_envs smarl_algos
                      ${CMAKE_DL_LIBS})
smarl_target_settings(smarl_experiments)
