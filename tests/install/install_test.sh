#!/usr/bin/env bash
# The path a user of smarl as a library takes, end to end (docs/install.md): install the build to a
# prefix, build the installed plugin template against it with find_package(smarl), list and train
# its algorithm through `smarl --plugin` (a two-iteration sweep against dgppo on its env), train a
# LidarSpread policy for two iterations, and run the deployment example and `smarl bench deploy`
# on that checkpoint.
#   install_test.sh BUILD_DIR
set -euo pipefail
build="$(cd "$1" && pwd)"
work="$build/install_test"
prefix="$work/prefix"
rm -rf "$work"
mkdir -p "$work"
cd "$work"

step() { echo "== $*"; }
fail() { echo "install test: $*" >&2; exit 1; }

step "install to $prefix"
cmake --install "$build" --prefix "$prefix" >install.log
for path in bin/smarl include/smarl/experiments/deployed_policy.h include/smarl/core/graph.h \
            share/smarl/experiments/quickstart.json share/smarl/experiments/base/recipe.json \
            share/smarl/tools/report_plots.py share/smarl/plugin_template/CMakeLists.txt; do
  [[ -e "$prefix/$path" ]] || fail "the install lacks $path"
done
ls "$prefix"/lib*/cmake/smarl/smarlConfig.cmake "$prefix"/lib*/cmake/smarl/smarlConfigVersion.cmake \
  >/dev/null || fail "the install lacks the CMake package"
ls "$prefix"/lib*/libsmarl_core.so >/dev/null || fail "the install lacks libsmarl_core.so"
# The installed binary runs from its own libraries and experiments, not the build tree's.
cd "$work"
"$prefix/bin/smarl" list experiments >list_experiments.txt || fail "installed smarl list experiments failed"
# (Through a file: a grep -q that stops reading would SIGPIPE the writer and fail the pipeline.)
grep -q 'quickstart' list_experiments.txt || fail "installed smarl lists no quickstart"

step "build the installed plugin template against the package"
launcher=()
if command -v ccache >/dev/null; then
  # The prefix is the same folder on every run, so ccache serves a rebuild.
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
generator=()
if command -v ninja >/dev/null; then generator=(-G Ninja); fi
cmake -S "$prefix/share/smarl/plugin_template" -B "$work/template" "${generator[@]}" \
  -DCMAKE_PREFIX_PATH="$prefix" "${launcher[@]}" >template_configure.log ||
  { cat template_configure.log; fail "the template does not configure"; }
cmake --build "$work/template" -j "${JOBS:-2}" >template_build.log ||
  { cat template_build.log; fail "the template does not build"; }
plugin="$work/template/libsmarl_plugin_template.so"
[[ -f "$plugin" ]] || fail "no $plugin"

step "smarl --plugin ... list"
"$prefix/bin/smarl" --plugin "$plugin" list algos | tee list_algos.txt
grep -q '^ *pid_lagrangian' list_algos.txt || fail "smarl list algos does not show pid_lagrangian"
"$prefix/bin/smarl" --plugin "$plugin" list envs >list_envs.txt || fail "smarl --plugin list envs failed"
grep -q '^ *LidarSwap' list_envs.txt || fail "smarl list envs does not show LidarSwap"

step "a two-iteration sweep: pid_lagrangian against dgppo on LidarSwap"
small='"train": {"iterations": 2, "num_envs": 2, "eval_every": 2, "eval_episodes": 2,
                 "save_every": 1, "runs_dir": "runs"},
       "env": {"max_steps": 32},
       "recipe": {"batch_size": 64, "epoch_ppo": 1, "rnn_step": 16}'
cat >sweep.json <<JSON
{"extends": "$prefix/share/smarl/plugin_template/experiments/pid_lagrangian_swap.json",
 "name": "plugin_smoke", $small,
 "sweep": {"train.seed": [0]}}
JSON
"$prefix/bin/smarl" --plugin "$plugin" sweep sweep.json --jobs 1 | tee sweep.txt
[[ $(grep -c ' done ' sweep.txt) == 2 ]] || fail "the sweep did not finish both runs"
grep -q 'algo=pid_lagrangian' sweep.txt && grep -q 'algo=dgppo' sweep.txt ||
  fail "the sweep did not run both algorithms"
pid_run=$(ls -d runs/plugin_smoke/pid_lagrangian/seed0_*)
grep -q '"pid/lambda"' "$pid_run/metrics.jsonl" || fail "pid_lagrangian logged no pid/lambda"
"$prefix/bin/smarl" report runs/plugin_smoke | tee report.txt
grep -q 'pid_lagrangian' runs/plugin_smoke/report.md || fail "the report does not list pid_lagrangian"

step "train a LidarSpread policy for two iterations, run it through the deployment API"
cat >quick.json <<JSON
{"extends": "smarl:quickstart.json", "name": "deploy_smoke", $small}
JSON
"$prefix/bin/smarl" train quick.json --no-progress >train.txt
run=$(ls -d runs/deploy_smoke/dgppo/seed0_*)
[[ -f "$run/checkpoints/2/policy.json" ]] || fail "the checkpoint has no policy.json"
"$work/template/run_policy" "$run" 32 | tee run_policy.txt
grep -q '^step 0:  agent 0 (' run_policy.txt || fail "run_policy printed no actions"
grep -q 'agent-actions/s' run_policy.txt || fail "run_policy printed no throughput"
"$prefix/bin/smarl" bench deploy "$run" --agents 1 --agents 8 --min-time 0.05 >bench.json
grep -q '"us_per_agent_step"' bench.json || fail "bench deploy reported no us_per_agent_step"
echo "install test: passed"
