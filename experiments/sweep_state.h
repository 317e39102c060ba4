// A sweep folder's state.json (the folder is described in sweep_runner.h): which run folder was
// started for which expansion of the sweep.
//
// state.json keys its folders by expansion index, but an index is only a position in the grid
// (the last axis varies fastest): adding a value to an axis — a seed to "train.seed", an algorithm
// to "algo" — renumbers the expansions after it. So a recorded folder belongs to the expansion
// whose training configuration (its resolved config without train.num_threads and the
// description) it was started with, wherever the grid now puts it: the folder mapped to the
// expansion's own index first, any other recorded folder otherwise. A recorded folder that no
// expansion has (an axis value was removed) is kept under "unmatched", and found again if the value
// comes back. An expansion that matches no folder while its own index holds such an unmatched
// folder is a changed experiment (an edited value or --set), never a grown grid: an error, so old
// runs are not silently orphaned and retrained.
#pragma once

#include <string>
#include <vector>

#include "core/config.h"
#include "experiments/sweep_runner.h"

namespace smarl::experiments {

struct SweepFolders {
  std::vector<std::string> run_dirs;   // by expansion index: its folder, or "" (none, or deleted)
  std::vector<std::string> unmatched;  // recorded folders that no expansion has
  int moved = 0;       // folders matched to an expansion state.json records under another number
  int unnumbered = 0;  // of the unmatched, those state.json still records under a number
  bool renumbered() const { return moved > 0 || unnumbered > 0; }
};

// What a run trains with: its resolved config without train.num_threads (the sweep's budget) and
// the description (prose: a corrected description does not make finished runs stale).
core::Json training_configuration(core::Json resolved);

// Matches state.json's folders to `plan`'s expansions (reads it without a lock: --list). Throws
// core::Error naming the run and its folder when the experiment changed (see above).
SweepFolders match_sweep_folders(const SweepPlan& plan);

// match_sweep_folders under state.lock, rewriting state.json under the current numbers (and the
// <index>.json copies of the runs' resolved_config.json) when renumbered(). Tasks of a job
// array that start together all compute the same matching, so the rewrite is the same for each.
SweepFolders claim_sweep_folders(const SweepPlan& plan);

// Records `run_dir` as expansion `index`'s folder, under state.lock (rereading state.json, so tasks
// that start at the same time all keep their entries).
void record_sweep_run(const SweepPlan& plan, int index, const std::string& run_dir);

}  // namespace smarl::experiments
