# libFuzzer targets (tools/fuzz.sh; clang only, configured with -DSMARL_FUZZ=ON). The readers they
# drive are compiled here once more, instrumented for coverage with ASan + UBSan, from their own
# sources: they need neither LibTorch nor the other libraries, so a fuzz build takes a minute.
set(smarl_fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)
add_library(smarl_fuzz_readers STATIC
  ${CMAKE_SOURCE_DIR}/core/atomic_file.cc
  ${CMAKE_SOURCE_DIR}/core/config.cc
  ${CMAKE_SOURCE_DIR}/core/errors.cc
  ${CMAKE_SOURCE_DIR}/core/install_paths.cc
  ${CMAKE_SOURCE_DIR}/core/metrics.cc
  ${CMAKE_BINARY_DIR}/generated/core/build_info.cc
  ${CMAKE_SOURCE_DIR}/experiments/checkpoint_manifest.cc
  ${CMAKE_SOURCE_DIR}/experiments/sweep_expansion.cc
)
target_include_directories(smarl_fuzz_readers PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_options(smarl_fuzz_readers PUBLIC ${smarl_fuzz_flags})
target_link_libraries(smarl_fuzz_readers PUBLIC nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})

set(SMARL_FUZZ_TARGETS fuzz_experiment_reader fuzz_metrics_jsonl fuzz_checkpoint_manifest)
foreach(target ${SMARL_FUZZ_TARGETS})
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE smarl_fuzz_readers)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
add_custom_target(fuzz_targets DEPENDS ${SMARL_FUZZ_TARGETS})
