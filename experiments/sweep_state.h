// A sweep folder's state.json (the folder is described in sweep_runner.h): which run folder was
// started for which expansion of the sweep.
//
// state.json keys its folders by expansion index, but an index is only a position in the grid
// (the last axis varies fastest): adding a value to an axis — a seed to "train.seed", an algorithm
// to "algo" — renumbers the expansions after it. So a recorded folder belongs to the expansion
// whose training configuration (its resolved config without train.num_threads and the
// description) it was started with, wherever the grid now puts it: the folder recorded under the
// expansion's own number first, then a finished folder recorded elsewhere, then any other. A
// recorded folder that no expansion has is
// - a removed value when it differs from the grid only in swept keys (a seed or an algorithm taken
//   out of the sweep block): kept under "unmatched", and found again if the value comes back;
// - a changed experiment otherwise (an edited base value, a --set): an error naming the folder and
//   the first key that differs, so that old runs are neither silently orphaned nor retrained.
#pragma once

#include <string>
#include <vector>

#include "core/config.h"
#include "experiments/sweep_runner.h"

namespace smarl::experiments {

struct SweepFolders {
  std::vector<std::string> run_dirs;   // by expansion index: its folder, or "" (none, or deleted)
  std::vector<std::string> unmatched;  // recorded folders that no expansion has
  int moved = 0;     // folders matched to an expansion state.json records under another number
  int restored = 0;  // folders matched to an expansion from "unmatched"
  int newly_unmatched = 0;  // of the unmatched, those state.json still records under a number
  bool renumbered() const { return moved > 0 || restored > 0 || newly_unmatched > 0; }
};

// Matches state.json's folders to `plan`'s expansions (reads it without a lock: --list). Throws
// core::Error for a changed experiment (see above) or a recorded folder whose
// resolved_config.json cannot be read.
SweepFolders match_sweep_folders(const SweepPlan& plan);

// match_sweep_folders under state.lock, rewriting state.json under the current numbers (and the
// <index>.json copies of the runs' resolved_config.json) when renumbered(). A task that starts
// later finds the rewritten file and nothing left to renumber.
SweepFolders claim_sweep_folders(const SweepPlan& plan);

// Records `run_dir` as expansion `index`'s folder, under state.lock, rereading state.json so that
// tasks starting at the same time all keep their entries. A different folder already recorded
// under `index` (by a task of a differently numbered grid) moves to "unmatched", never dropped.
void record_sweep_run(const SweepPlan& plan, int index, const std::string& run_dir);

// The file a sweep holds an exclusive flock on while it trains a run folder: <run>/sweep.lock.
// Grid numbers change, so the lock belongs to the folder, not to the number.
std::string run_lock_path(const std::string& run_dir);

}  // namespace smarl::experiments
