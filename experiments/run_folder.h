// The folder of one training run (DESIGN §8):
//   runs/<experiment>/<algo>/seed<k>_<YYYYmmdd-HHMMSS>/
//     resolved_config.json   the experiment with every default written out (retrains the run)
//     metrics.jsonl, metrics.csv   one row per iteration
//     checkpoints/<iteration>/     networks, optimisers, random streams, trainer_state.json
//     eval/, videos/
//     done.json              written last, once the final evaluation and checkpoint are in place
//     train.log              the output of `smarl train` when a sweep started the run
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "experiments/experiment_spec.h"

namespace smarl::experiments {

// Creates a new, unique run folder for `spec` under spec.train.runs_dir.
std::string create_run_folder(const ExperimentSpec& spec);

std::string checkpoint_dir(const std::string& run_dir, int64_t iteration);

// The highest complete checkpoint of a run (folders are renamed into place, so every listed
// one is complete), or nullopt.
std::optional<int64_t> latest_checkpoint(const std::string& run_dir);
// Every checkpoint iteration of the run, newest first.
std::vector<int64_t> checkpoints_newest_first(const std::string& run_dir);
// The folder of checkpoint `iteration` after checking it against its manifest. Throws
// CheckpointError "<run>: no checkpoint K (latest: L)", "<run>: the run has no checkpoint" or
// "<run>: checkpoint K is damaged (<what>)".
std::string intact_checkpoint_dir(const std::string& run_dir, int64_t iteration);

// <run_dir>/done.json: {"iterations", "env_steps", "wall_time", "eval/reward", "eval/violation",
// "eval/safe_rate", ...} of the final evaluation. train() writes it (atomically) as its very last
// step and a resumed run removes it first, so a folder without it is unfinished: killed, failed or
// still running (`smarl train --resume` completes it).
std::string done_marker_path(const std::string& run_dir);
bool run_finished(const std::string& run_dir);

// Reads <run_dir>/resolved_config.json; throws CheckpointError if the run folder is not one.
core::Json read_resolved_config(const std::string& run_dir);

}  // namespace smarl::experiments
