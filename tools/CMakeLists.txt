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
  cli/select_command.cc
  cli/average_command.cc
  cli/sweep_command.cc
  cli/train_command.cc
)
target_link_libraries(smarl PRIVATE smarl_experiments smarl_models CLI11::CLI11 benchmark::benchmark)
smarl_executable(smarl)
# Its one per-file definition keeps it off the shared precompiled header.
# The release-rate call needs gperftools' header (libgoogle-perftools-dev, which tools/setup.sh
# installs); a tcmalloc found without it links but keeps its default release rate.
set(smarl_with_tcmalloc 0)
if(SMARL_USE_TCMALLOC)
  find_path(SMARL_GPERFTOOLS_INCLUDE gperftools/malloc_extension.h)
  if(SMARL_GPERFTOOLS_INCLUDE)
    set(smarl_with_tcmalloc 1)
  else()
    message(STATUS "smarl: no gperftools/malloc_extension.h: tcmalloc keeps its default release rate")
  endif()
endif()
set_source_files_properties(keep_freed_memory.cc PROPERTIES
  COMPILE_DEFINITIONS "SMARL_WITH_TCMALLOC=${smarl_with_tcmalloc}" SKIP_PRECOMPILE_HEADERS ON)
# The CLI binary sits at build/smarl, as the README says.
set_target_properties(smarl PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
