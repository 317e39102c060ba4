#!/usr/bin/env bash
# The main job: installs what is missing, builds (Release) the smarl binary and its libraries only
# (tools/test.sh builds the tests), trains DGPPO on LidarSpread with
# experiments/quickstart.json, evaluates the final policy on 32 fixed episodes with a video, draws
# the learning curve, and prints the run folder. Extra arguments go to `smarl train`
# (e.g. tools/run.sh --set train.iterations=10).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
BUILD_DIR="$build_dir" TARGETS=smarl "$root/tools/setup.sh"
cd "$root"
smarl="$build_dir/smarl"
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
"$smarl" train quickstart "$@" | tee "$log"
run_dir="$(tail -n 1 "$log")"
"$smarl" eval "$run_dir" --episodes 32 --video --video-episodes 2
# Debian's python3 carries python3-matplotlib (another python3 may come first on PATH).
python=/usr/bin/python3
[[ -x "$python" ]] || python=python3
"$python" "$root/tools/plot.py" "$run_dir"
echo "final figures and time per iteration ($run_dir/done.json):"
cat "$run_dir/done.json"
echo "run folder: $run_dir"
