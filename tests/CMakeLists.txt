include(GoogleTest)

# One GoogleTest binary per library (DESIGN §2); tests/testing/ holds shared helpers.
# A test is stopped after 120 s: the slowest one takes about 30 s here (tools/test.sh lists the
# slowest), so a hung test fails in minutes instead of holding CI.
# Sanitized binaries (tools/sanitize.sh) run 2-5x slower: their limit is 4x.
if(SMARL_SANITIZE)
  set(SMARL_TEST_TIMEOUT 480)
else()
  set(SMARL_TEST_TIMEOUT 120)
endif()
function(smarl_test_binary target)
  add_executable(${target} ${ARGN})
  # smarl_test_paths (tests/experiments/CMakeLists.txt): tests/testing/test_paths.h's values.
  target_link_libraries(${target} PRIVATE GTest::gtest GTest::gmock GTest::gtest_main smarl_test_paths)
  smarl_executable(${target})
  gtest_discover_tests(${target} TEST_PREFIX "${target}." DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${SMARL_TEST_TIMEOUT}
                       WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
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
