# One ctest per GoogleTest suite instead of one per test (run in script mode after a test binary
# is linked; tests/CMakeLists.txt). Each process pays LibTorch's start-up (~0.7 s) once per suite
# instead of once per test, which was most of the suite's wall time.
#   BIN      the test binary           PREFIX   ctest name prefix (the binary's name)
#   OUT      the file of add_test lines to write
#   WORKDIR  the tests' working directory
#   RESULTS  folder for each suite's GoogleTest JSON report (per-test times and skips, which
#            tools/test.sh summarises: ctest itself sees one result per suite)
#   BASE_TIMEOUT, PER_TEST_TIMEOUT   a suite's limit: BASE + PER_TEST x its number of tests
cmake_minimum_required(VERSION 3.18)
foreach(var BIN PREFIX OUT WORKDIR RESULTS BASE_TIMEOUT PER_TEST_TIMEOUT)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "gtest_suites.cmake: ${var} is not set")
  endif()
endforeach()

execute_process(COMMAND "${BIN}" --gtest_list_tests WORKING_DIRECTORY "${WORKDIR}" TIMEOUT 120
                OUTPUT_VARIABLE listing ERROR_VARIABLE errors RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "${BIN} --gtest_list_tests failed (${status}):\n${errors}")
endif()

# The listing: "Suite.  # TypeParam = ..." lines, each followed by "  Test  # GetParam() = ..." lines.
string(REPLACE ";" "\\;" listing "${listing}")
string(REPLACE "\n" ";" lines "${listing}")
set(suites "")
foreach(line IN LISTS lines)
  if(line MATCHES "^([^ #][^ ]*)\\.( .*)?$")
    set(suite "${CMAKE_MATCH_1}")
    list(APPEND suites "${suite}")
    set(count_${suite} 0)
  elseif(line MATCHES "^  [^ ]" AND DEFINED suite)
    math(EXPR count_${suite} "${count_${suite}} + 1")
  endif()
endforeach()
if(suites STREQUAL "")
  message(FATAL_ERROR "${BIN} lists no test suite:\n${listing}")
endif()

set(text "# Written by tools/cmake/gtest_suites.cmake from ${BIN} --gtest_list_tests\n")
foreach(suite IN LISTS suites)
  if(suite MATCHES "^DISABLED_")
    continue()
  endif()
  math(EXPR timeout "${BASE_TIMEOUT} + ${PER_TEST_TIMEOUT} * ${count_${suite}}")
  set(name "${PREFIX}.${suite}")
  string(REPLACE "/" "_" report "${name}")  # parameterised suites are named Prefix/Suite
  string(APPEND text
    "add_test([=[${name}]=] [==[${BIN}]==] [=[--gtest_filter=${suite}.*]=] "
    "[==[--gtest_output=json:${RESULTS}/${report}.json]==])\n"
    "set_tests_properties([=[${name}]=] PROPERTIES WORKING_DIRECTORY [==[${WORKDIR}]==] "
    "TIMEOUT ${timeout})\n")
endforeach()
file(MAKE_DIRECTORY "${RESULTS}")
file(WRITE "${OUT}" "${text}")
