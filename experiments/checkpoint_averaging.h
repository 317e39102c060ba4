// `smarl average DIR` (docs/cli.md): every finished run under DIR gets a checkpoint whose actor
// is the mean of its actors over the tail of training, for `smarl eval --averaged` and `smarl
// scaling --checkpoints averaged`. A run's policy swings between checkpoints
// (docs/research-notes.md); the mean of the weights (stochastic weight averaging) is one policy
// that needs no evaluation to be chosen. The candidates are `smarl select`'s: the scheduled
// checkpoints from a share of training on (checkpoint_selection.h), the same for every algorithm.
//
// Files: RUN/averaged/, a checkpoint folder (the latest checkpoint's files, its actor.pt replaced
// by the mean; experiments/module_archive_average.h) with averaged.json (the share, the averaged
// checkpoints, the run's latest) and a manifest; it is written atomically and replaced by a new
// average. Only the actor is averaged: the critics and optimiser states are the latest
// checkpoint's, so RUN/averaged evaluates and deploys (experiments/deployed_policy.h) but is not
// for resuming training.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "experiments/registries.h"

namespace smarl::experiments {

struct AveragingOptions {
  // Candidates: the scheduled checkpoints at iteration >= from * the run's final iteration.
  double from = 0.5;
};

// RUN/averaged
std::string averaged_dir(const std::string& run_dir);

struct RunAverage {
  std::string run_dir, label;
  int64_t seed = 0;
  std::vector<int64_t> checkpoints;  // averaged, increasing; the last is the run's latest
};

struct Averaging {
  std::vector<RunAverage> runs;      // in `smarl report`'s order
  std::vector<std::string> skipped;  // unfinished or without checkpoints
};

// Averages and writes every finished run's RUN/averaged. `progress` gets a line per run. Throws
// core::ConfigError for bad options, core::Error when DIR has no finished run or a run's
// checkpoints cannot be averaged (damaged, or actors of different shapes), core::IoError when a
// file cannot be written.
Averaging average_checkpoints(const std::string& dir, const AveragingOptions& options,
                              const Registries& registries,
                              const std::function<void(const std::string&)>& progress);

// The one run's average, as average_checkpoints writes it: the mean of the actors of `checkpoints`
// (iterations of the run, increasing, the last its latest) into RUN/averaged.
void write_averaged_checkpoint(const std::string& run_dir, const std::vector<int64_t>& checkpoints,
                               double from);

// The checkpoints RUN/averaged averages; nullopt when the run has none. Throws core::Error when it
// cannot be read, is damaged (checkpoint_manifest.h), or was made before the run's latest
// checkpoint (stale: "run `smarl average` again").
std::optional<std::vector<int64_t>> averaged_checkpoints(const std::string& run_dir);

}  // namespace smarl::experiments
