add_executable(smarl
  smarl.cc
  keep_freed_memory.cc
  bench/bench_runner.cc
  cli/archive_command.cc
  cli/bench_bullet.cc
  cli/bench_command.cc
  cli/bench_deploy.cc
  cli/bench_env.cc
  cli/bench_eval.cc
  cli/bench_models.cc
  cli/bench_train.cc
  cli/check_command.cc
  cli/eval_command.cc
  cli/export_command.cc
  cli/list_command.cc
  cli/report_command.cc
  cli/scaling_command.cc
  cli/sweep_command.cc
  cli/train_command.cc
)
target_link_libraries(smarl PRIVATE smarl_experiments smarl_models CLI11::CLI11 benchmark::benchmark)
smarl_executable(smarl)
# Its one per-file definition keeps it off the shared precompiled header.
if(SMARL_USE_TCMALLOC)
  set(smarl_with_tcmalloc 1)
else()
  set(smarl_with_tcmalloc 0)
endif()
set_source_files_properties(keep_freed_memory.cc PROPERTIES
  COMPILE_DEFINITIONS "SMARL_WITH_TCMALLOC=${smarl_with_tcmalloc}" SKIP_PRECOMPILE_HEADERS ON)
# The CLI binary sits at build/smarl, as the README says.
set_target_properties(smarl PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
