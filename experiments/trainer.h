// The training loop (spec/algos.md §4.1, DESIGN §5, §8): builds env and algorithm from the
// registries, evaluates on fixed seeds every eval_every iterations, checkpoints every save_every
// iterations (before that iteration's update, as the reference: checkpoint k holds the networks
// after k updates), logs one metrics row per iteration, and resumes a killed run from its last
// checkpoint.
//
// Data-parallel (TrainOptions::communicator with several ranks): every rank builds the same
// networks (rank 0's are broadcast after building or loading), collects its own num_envs episodes
// (env seeds by global index rank·num_envs + b) and takes the same averaged-gradient steps; rank 0
// alone evaluates, writes the run folder, metrics (rollout figures and env steps of all ranks, its
// own losses) and checkpoints; the others only read a resumed run's checkpoint. Every rank must
// have rank 0's configuration (checked first) and its networks still equal rank 0's at the end.
#pragma once

#include <functional>
#include <iosfwd>
#include <memory>
#include <string>

#include "core/distributed.h"

#include "experiments/episode_metrics.h"
#include "experiments/experiment_spec.h"
#include "experiments/registries.h"

namespace smarl::experiments {

struct TrainOptions {
  std::string resume_dir;  // continue this run folder instead of creating one
  bool show_progress = true;
  std::shared_ptr<core::Communicator> communicator = nullptr;  // data-parallel ranks, or null
  // When set, LibTorch's profiler records every training iteration but the first (collect and
  // update; not evaluations or checkpoints) and rank 0 writes the op table (OpProfile::table)
  // to this JSON file at the end.
  std::string profile_ops_file = {};
  // Polled after every iteration but the last (core/stop_signals.h): a non-zero signal number
  // stops the run there with a checkpoint of the next iteration, so that `--resume` continues it
  // bitwise. With ranks, every rank stops after the same iteration (any rank's signal counts).
  std::function<int()> stop_signal = {};
};

struct TrainResult {
  std::string run_dir;
  EpisodeMetrics initial_eval;  // iteration 0 (the untrained policy); empty when resumed past it
  EpisodeMetrics final_eval;
  int64_t iterations = 0;
  int stopped_by = 0;       // the signal that stopped the run early (TrainOptions::stop_signal)
  int64_t stopped_at = -1;  // the iteration its checkpoint resumes from, when stopped_by != 0
};

TrainResult train(const ExperimentSpec& spec, const Registries& registries,
                  const TrainOptions& options, std::ostream& log);

// The spec of an existing run folder (its resolved_config.json).
ExperimentSpec load_run_spec(const std::string& run_dir, const Registries& registries);

// Threads to use for `num_threads` = 0 (one per core) or the given count.
int resolve_threads(int num_threads);

}  // namespace smarl::experiments
