#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/, clang, ASan + UBSan) into build-fuzz/ and fuzzes one
# target, or every one in turn, for SECONDS each, starting from the seed corpus in
# tests/data/fuzz/<target>/ (docs/building.md#fuzzing). New inputs go to build-fuzz/corpus/<target>/;
# a finding (crash, sanitizer report, an exception other than smarl's one-line errors) stops the run
# and is written to build-fuzz/findings/<target>/ — fix it and keep the input in the seed corpus
# as a regression case.
#   tools/fuzz.sh TARGET|all SECONDS
#   targets: experiment_reader, metrics_jsonl, checkpoint_manifest
#   FUZZ_SEED  libFuzzer's random seed (default: a new one each run); CI fixes it, so that its
#              smoke run mutates the same inputs every time
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${FUZZ_BUILD_DIR:-$root/build-fuzz}"
all_targets=(experiment_reader metrics_jsonl checkpoint_manifest)
if [[ $# -ne 2 || ! "$2" =~ ^[0-9]+$ || "$2" -lt 1 ]]; then
  echo "usage: tools/fuzz.sh TARGET|all SECONDS   (targets: ${all_targets[*]})" >&2
  exit 2
fi
if [[ "$1" == all ]]; then
  targets=("${all_targets[@]}")
elif [[ " ${all_targets[*]} " == *" $1 "* ]]; then
  targets=("$1")
else
  echo "tools/fuzz.sh: unknown target '$1' (targets: ${all_targets[*]})" >&2
  exit 2
fi
seconds="$2"

# The readers need neither LibTorch's build nor tests: only the fuzz targets are built.
build_targets=()
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
EXTRA_PACKAGES="clang libclang-rt-dev" BUILD_DIR="$build_dir" BUILD_TYPE=RelWithDebInfo \
  CMAKE_ARGS="-DCMAKE_CXX_COMPILER=clang++ -DSMARL_FUZZ=ON -DSMARL_BUILD_TESTS=OFF -DSMARL_USE_TCMALLOC=OFF" \
  TARGETS="${build_targets[*]}" "$root/tools/setup.sh"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
status=0
for t in "${targets[@]}"; do
  corpus="$build_dir/corpus/$t"
  findings="$build_dir/findings/$t"
  mkdir -p "$corpus" "$findings"
  log="$build_dir/fuzz_$t.log"
  echo "smarl fuzz: $t for $seconds s (log: $log)"
  set +e
  # -rss_limit_mb: the readers hold one small document; -max_len: experiment files are small.
  "$build_dir/tests/fuzz/fuzz_$t" "$corpus" "$root/tests/data/fuzz/$t" \
    -max_total_time="$seconds" -max_len=4096 -rss_limit_mb=2048 -timeout=10 \
    -artifact_prefix="$findings/" -print_final_stats=1 ${FUZZ_SEED:+-seed="$FUZZ_SEED"} \
    >"$log" 2>&1
  rc=$?
  set -e
  runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo "?")
  if [[ $rc -ne 0 ]]; then
    status=1
    echo "smarl fuzz: $t FOUND A FAULT after $runs executions; the input is in $findings/:" >&2
    grep -E "ERROR|runtime error|terminate|SUMMARY|Test unit written" "$log" | awk 'NR <= 20' >&2 || true
  else
    echo "smarl fuzz: $t: $runs executions, no finding ($(ls "$corpus" | wc -l) corpus inputs)"
  fi
done
exit "$status"
