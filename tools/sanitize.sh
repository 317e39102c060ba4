#!/usr/bin/env bash
# Builds smarl with AddressSanitizer + UndefinedBehaviorSanitizer into build-sanitize/ (tcmalloc off:
# ASan brings its own allocator) and runs the test suite there through tools/test.sh
# (docs/building.md#sanitizers). Any ASan report or UBSan finding fails the test that hit it.
# Arguments go to ctest (e.g. tools/sanitize.sh -R smarl_core_tests; TARGETS="smarl_core_tests"
# builds only that binary).
#   JOBS  parallel compile jobs and ctest processes (default: number of cores)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${SANITIZE_BUILD_DIR:-$root/build-sanitize}"

# detect_leaks=0: LibTorch and OpenBLAS keep allocations alive until exit (thread pools, registries,
# static caches) that LeakSanitizer would list in every process; use-after-free, overflows and
# double frees are still caught. halt_on_error: the first report ends the process with an error.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0:halt_on_error=1:abort_on_error=0:strict_string_checks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
# (The sanitized binaries run 2-5x slower; tests/CMakeLists.txt gives them a 4x longer limit.)
set +e
BUILD_DIR="$build_dir" BUILD_TYPE=RelWithDebInfo \
  CMAKE_ARGS="-DSMARL_SANITIZE=ON -DSMARL_USE_TCMALLOC=OFF" "$root/tools/test.sh" "$@"
status=$?
set -e
findings=$(grep -cE "ERROR: AddressSanitizer|runtime error:" "$build_dir/ctest.log" || true)
echo "smarl sanitize: $findings sanitizer report(s)"
exit "$status"
