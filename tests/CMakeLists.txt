# One GoogleTest binary per library (DESIGN §2); tests/testing/ holds shared helpers.
# ctest runs one process per GoogleTest suite (tools/cmake/gtest_suites.cmake, written after each
# link): LibTorch's start-up is paid once per suite, not once per test. A suite is stopped after
# 300 s plus 10 s per test (the slowest suites, DataParallel and SafetyLearning, take 50-80 s on
# a busy 2-CPU machine; tools/test.sh lists the slowest tests from the suites' JSON reports), so
# a hung test fails in minutes instead of holding CI. Sanitized binaries (tools/sanitize.sh) run
# 2-5x slower: their limits are 4x.
if(SMARL_SANITIZE)
  set(SMARL_SUITE_TIMEOUT 1200)
  set(SMARL_PER_TEST_TIMEOUT 40)
else()
  set(SMARL_SUITE_TIMEOUT 300)
  set(SMARL_PER_TEST_TIMEOUT 10)
endif()
set(SMARL_TEST_RESULTS ${CMAKE_BINARY_DIR}/test_results)
function(smarl_test_binary target)
  add_executable(${target} ${ARGN})
  # smarl_test_paths (tests/experiments/CMakeLists.txt): tests/testing/test_paths.h's values.
  target_link_libraries(${target} PRIVATE GTest::gtest GTest::gmock GTest::gtest_main smarl_test_paths)
  smarl_executable(${target})
  set(suites_file ${CMAKE_CURRENT_BINARY_DIR}/${target}_suites.cmake)
  # Written after every link; the script is a link dependency, so a change to it relinks.
  # (A sanitized binary lists its tests without LeakSanitizer: LibTorch's pools live to exit.)
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0
            ${CMAKE_COMMAND} -D BIN=$<TARGET_FILE:${target}> -D PREFIX=${target}
            -D OUT=${suites_file} -D WORKDIR=${CMAKE_BINARY_DIR} -D RESULTS=${SMARL_TEST_RESULTS}
            -D BASE_TIMEOUT=${SMARL_SUITE_TIMEOUT} -D PER_TEST_TIMEOUT=${SMARL_PER_TEST_TIMEOUT}
            -P ${CMAKE_SOURCE_DIR}/tools/cmake/gtest_suites.cmake
    BYPRODUCTS ${suites_file} VERBATIM)
  set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS ${CMAKE_SOURCE_DIR}/tools/cmake/gtest_suites.cmake)
  # ctest reads this file; before the first link it names the missing binary as a failing test.
  set(include_file ${CMAKE_CURRENT_BINARY_DIR}/${target}_include.cmake)
  file(WRITE ${include_file}
       "if(EXISTS [==[${suites_file}]==])\n  include([==[${suites_file}]==])\nelse()\n"
       "  add_test(${target}_NOT_BUILT ${target}_NOT_BUILT)\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${include_file})
endfunction()

add_subdirectory(core)
add_subdirectory(envs)
add_subdirectory(experiments)
add_subdirectory(algos)
add_subdirectory(models)
# The install test builds an uninstrumented project against the installed libraries: not in a
# sanitized build (tools/sanitize.sh), whose libraries need the sanitizer runtimes linked first.
if(NOT SMARL_SANITIZE)
  add_subdirectory(install)
endif()
