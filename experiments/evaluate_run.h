// `smarl eval` (DESIGN §8, spec/algos.md §4.5): evaluates a checkpoint of a run folder on fixed
// episodes, possibly on more agents than it was trained on (the generalisation study), and writes
// the figures as JSON under RUN/eval/ and MP4s under RUN/videos/<K>/.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/config.h"
#include "experiments/evaluate.h"
#include "experiments/registries.h"

namespace smarl::experiments {

struct EvalRunOptions {
  int64_t checkpoint = -1;  // -1: the latest
  // Evaluate RUN/averaged, the actor averaged over checkpoints by `smarl average`
  // (experiments/checkpoint_averaging.h), instead of a checkpoint; needs checkpoint -1.
  bool averaged = false;
  int episodes = 32;
  int agents = 0;           // 0: as trained
  int obstacles = -1;       // -1: as trained (scaled with keep_density)
  // With `agents`: keep the trained agent density and obstacle density, i.e. scale env.area_size
  // by sqrt(agents / trained agents) and env.num_obstacles by agents / trained agents (rounded),
  // for the keys the env has. An explicit `obstacles` wins over the scaling.
  bool keep_density = false;
  std::vector<std::string> env_overrides;  // "key=value" on the env section (after the above)
  bool stochastic = false;
  int video_episodes = 0;
  uint64_t seed = 1234;
};

struct EvalRunResult {
  int64_t checkpoint = 0;  // with `averaged`, the last averaged checkpoint (the run's latest)
  std::vector<int64_t> averaged_checkpoints;  // empty unless `averaged`
  core::Json env_config;     // the env the policy was evaluated in
  int num_agents = 0;
  EvalResult eval;
  std::string json_path;     // RUN/eval/<eval_json_path's name>
  std::vector<std::string> video_paths;
};

// The env config `options` makes of the trained one: agents, density scaling, obstacles, overrides
// (in that order). Throws ConfigError for an override that does not apply.
core::Json eval_env_config(const core::Json& trained, const EvalRunOptions& options);

// What evaluate_run evaluates with: the run's algorithm loaded from the chosen checkpoint, and its
// env at the options' agents, density and overrides with one env per episode (and the run's
// thread count for the env pool; LibTorch set to one thread). Throws as evaluate_run does.
struct EvalSetup {
  int64_t checkpoint = 0;
  std::vector<int64_t> averaged_checkpoints;
  core::Json env_config;
  std::unique_ptr<envs::VecEnv> env;
  std::unique_ptr<algos::Algorithm> algorithm;
};
EvalSetup prepare_evaluation(const std::string& run_dir, const EvalRunOptions& options,
                             const Registries& registries);

// One key of an evaluated env config as the count tables print it (smarl eval, smarl scaling):
// floats with 4 significant digits, anything else as JSON, "-" when the key is absent.
std::string env_config_value(const core::Json& env, const char* key);

// 8 hex digits naming a list of env overrides ("key=value", in order): the <h> of _set<h> below.
std::string overrides_tag(const std::vector<std::string>& overrides);

// The JSON file evaluate_run writes for checkpoint `checkpoint` at `num_agents` agents:
// RUN/eval/ckpt<K>_n<N>_ep<E>[_obs<M>][_density][_set<h>][_stochastic][_seed<S>].json (the seed
// only when it is not EvalRunOptions' default); avg<K>_... instead of ckpt<K>_... with `averaged`
// (K the last averaged checkpoint).
std::string eval_json_path(const std::string& run_dir, int64_t checkpoint, int num_agents,
                           const EvalRunOptions& options);

// The evaluation saved in `file` when it is there, whole, deterministic, of this checkpoint,
// episode count, env and episode seed (a file without one has the default's), of an actor
// averaged over exactly `averaged` (empty: a plain checkpoint), and has the normalised cost
// (older ones do not); nullopt otherwise (a torn or foreign file too: it is evaluated again and
// rewritten atomically).
std::optional<core::Json> read_saved_evaluation(const std::string& file, int64_t checkpoint,
                                                int episodes, const core::Json& env, uint64_t seed,
                                                const std::vector<int64_t>& averaged = {});

// Throws CheckpointError for a run without that checkpoint (naming the latest one), ConfigError
// for an env the options make invalid.
EvalRunResult evaluate_run(const std::string& run_dir, const EvalRunOptions& options,
                           const Registries& registries);

}  // namespace smarl::experiments
