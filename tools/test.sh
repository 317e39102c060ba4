#!/usr/bin/env bash
# Installs what is missing, builds everything (tests included), and runs the whole test suite with
# ctest. Prints the build time (tools/setup.sh), ctest's wall time, the slowest tests and the skipped ones.
# Arguments go to ctest (e.g. tools/test.sh -R smarl_core_tests).
#   JOBS          parallel compile jobs and ctest processes (default: number of cores)
#   SLOWEST       how many of the slowest tests to list (default: 10)
# No pipeline here ends in a reader that stops early (head, grep -q): under pipefail the writer's
# SIGPIPE (exit 141) would fail a green run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
BUILD_DIR="$build_dir" "$root/tools/setup.sh"

log="$build_dir/ctest.log"
results="$build_dir/test_results"  # each suite's GoogleTest JSON report (tests/CMakeLists.txt)
rm -rf "$results" && mkdir -p "$results"
start=$(date +%s)
set +e
ctest --test-dir "$build_dir" --output-on-failure -j "${JOBS:-$(nproc)}" "$@" 2>&1 | tee "$log"
status=${PIPESTATUS[0]}
set -e
seconds=$(( $(date +%s) - start ))

# Per-test figures come from the suites' GoogleTest reports (one ctest process per suite);
# ctest's own result lines give the suite processes and the install test.
echo "smarl test: the ${SLOWEST:-10} slowest ctest processes"
grep -E '^ *[0-9]+/[0-9]+ +Test +#[0-9]+: ' "$log" |
  sed -E 's/^ *[0-9]+\/[0-9]+ +Test +#[0-9]+: ([^ ]+) .* ([0-9.]+) sec.*$/\2 \1/' |
  sort -rn | awk -v n="${SLOWEST:-10}" 'NR <= n { printf "  %8.2f s  %s\n", $1, $2 }' || true
python3 "$root/tools/test_results.py" "$results" "${SLOWEST:-10}" "$log" || echo "smarl test: (the suites' reports could not be summarised)"
echo "smarl test: ctest took $seconds s"
# Repeat ctest's verdict last, where CI reads it.
grep -E '^[0-9]+% tests passed' "$log" | tail -n 1 || true
exit "$status"
