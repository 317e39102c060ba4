// `smarl select DIR` (docs/cli.md): a checkpoint of every finished run under DIR chosen on
// held-out episodes, for `smarl scaling --checkpoints selected`. A run's policy swings between
// checkpoints (docs/research-notes.md), so the last one is a draw from that swing; the selection
// evaluates each checkpoint from a share of training on (`from`) at the trained agent count on
// episodes of their own root seed, and picks the safest (then the cheapest, then the latest).
// Every algorithm of DIR gets the same rule, episodes and candidates.
//
// Files: RUN/eval/selection.json (the options, every candidate's figures and the chosen
// checkpoint), and DIR/selection.md (a table per run). The evaluations are RUN/eval/<name>.json as
// `smarl eval --checkpoint K --episodes E --seed S` writes them; one already on disk of the same
// checkpoint, episodes and env is read back instead of run again.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "experiments/registries.h"
#include "experiments/report_origin.h"

namespace smarl::experiments {

struct SelectionOptions {
  int episodes = 64;
  // Root seed of the selection's episodes. Not smarl eval's default (EvalRunOptions::seed, what
  // `smarl scaling` evaluates on: refused), so the chosen checkpoint is not scored again on the
  // episodes it was chosen on; and best not a run's train.seed (the trainer's own evaluations).
  uint64_t seed = 4242;
  // Candidates: the scheduled checkpoints (on_save_schedule) at iteration >= from * the run's
  // final iteration.
  double from = 0.5;
};

// One evaluated checkpoint.
struct CheckpointScore {
  int64_t checkpoint = 0;
  double safe_rate = 0, normalized_cost = 0, reward = 0;
};

// The first candidate iteration: ceil(from * latest), where a product a rounding error above an
// integer counts as that integer (0.55 * 100 -> 55).
int64_t first_candidate(double from, int64_t latest);

// Whether a checkpoint is one the trainer writes on schedule (every save_every iterations, and
// the final one) rather than one a stop wrote (SIGTERM or SIGINT): only those are
// candidates, so that every run of a study offers the same iterations however often it was
// stopped and resumed.
bool on_save_schedule(int64_t checkpoint, int64_t latest, int64_t save_every);

// The candidates of a run whose latest checkpoint is `latest`: its scheduled checkpoints at
// iteration >= first_candidate(from, latest), increasing (`smarl select` and `smarl average`).
std::vector<int64_t> scheduled_candidates(const std::string& run_dir, int64_t latest,
                                          int64_t save_every, double from);

// The rule: the highest safe rate (NaN counts as the lowest); among equal ones the lowest
// normalised cost (NaN counts as the highest); then the latest checkpoint. Throws core::Error for
// an empty list.
int64_t choose_checkpoint(const std::vector<CheckpointScore>& scores);

struct RunSelection {
  std::string run_dir, label;
  int64_t seed = 0;
  std::vector<CheckpointScore> candidates;  // by checkpoint
  int64_t chosen = 0;
  int64_t latest = 0;
};

struct Selection {
  std::vector<RunSelection> runs;    // in `smarl report`'s order
  std::vector<std::string> skipped;  // unfinished or without checkpoints
  int evaluated = 0, reused = 0;
};

// Evaluates and writes every run's RUN/eval/selection.json. `progress` gets a line before each
// evaluation it runs. Throws core::ConfigError for bad options, core::Error when DIR has no
// finished run.
Selection select_checkpoints(const std::string& dir, const SelectionOptions& options,
                             const Registries& registries,
                             const std::function<void(const std::string&)>& progress);

// DIR/selection.md: per run the candidates' safe rate, normalised cost and reward, the chosen one
// marked.
void write_selection_table(const Selection& selection, const SelectionOptions& options,
                           const std::string& dir, const ReportOrigin& origin);

// RUN/eval/selection.json's chosen checkpoint; nullopt when the file is absent. Throws core::Error
// for a file that cannot be read or names a checkpoint the run no longer has.
std::optional<int64_t> selected_checkpoint(const std::string& run_dir);

// RUN/eval/selection.json
std::string selection_file(const std::string& run_dir);

}  // namespace smarl::experiments
