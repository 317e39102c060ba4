#!/usr/bin/env bash
# The main job. Installs what is missing and builds; then (until training lands) shows what is
# registered: the envs, algorithms and experiment files.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
BUILD_DIR="$build_dir" "$root/tools/setup.sh"
cd "$root"
for what in envs algos experiments; do
  echo "== smarl list $what"
  "$build_dir/smarl" list "$what"
done
