// The training loop (spec/algos.md §4.1, DESIGN §5, §8): builds env and algorithm from the
// registries, evaluates on fixed seeds every eval_every iterations, checkpoints every save_every
// iterations (before that iteration's update, as the reference: checkpoint k holds the networks
// after k updates), logs one metrics row per iteration, and resumes a killed run from its last
// checkpoint.
#pragma once

#include <iosfwd>
#include <string>

#include "experiments/episode_metrics.h"
#include "experiments/experiment_spec.h"
#include "experiments/registries.h"

namespace smarl::experiments {

struct TrainOptions {
  std::string resume_dir;  // continue this run folder instead of creating one
  bool show_progress = true;
};

struct TrainResult {
  std::string run_dir;
  EpisodeMetrics initial_eval;  // iteration 0 (the untrained policy); empty when resumed past it
  EpisodeMetrics final_eval;
  int64_t iterations = 0;
};

TrainResult train(const ExperimentSpec& spec, const Registries& registries,
                  const TrainOptions& options, std::ostream& log);

// The spec of an existing run folder (its resolved_config.json).
ExperimentSpec load_run_spec(const std::string& run_dir, const Registries& registries);

// Threads to use for `num_threads` = 0 (one per core) or the given count.
int resolve_threads(int num_threads);

}  // namespace smarl::experiments
