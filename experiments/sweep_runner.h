// `smarl sweep` (DESIGN §7–9): runs every expansion of an experiment's "sweep" block (expand_sweep)
// as a child `smarl train` process, J at a time on this machine, or one expansion per task of a
// Slurm job array (SweepOptions::task), and resumes an interrupted sweep.
//
// A run is an expansion of the grid, known by its training configuration. The sweep folder
// <runs_dir>/<name>/sweep/ (runs_dir and name of expansion 0) holds
// - state.json: {"experiment": name, "runs": {"<index>": "<run folder relative to the sweep
//   folder>"}, "unmatched": [...]}; sweep_state.h says how folders are matched to expansions when
//   the grid grows (a seed added) or shrinks;
// - <index>.json: the resolved document of expansion <index> as its run was started (a copy of
//   the run's resolved_config.json);
// - lock: flock, held exclusively by a whole sweep and shared by each task of a job array, so a
//   whole sweep never runs beside tasks (or another whole sweep) on the same runs;
// - <index>.lock: flock, held exclusively by the task running expansion <index>, so two tasks of
//   one grid never drive the same expansion; and each run folder's sweep.lock (run_lock_path),
//   held exclusively while a sweep or task trains that folder, so that tasks of two differently
//   numbered grids (a seed added while the old array still runs) never train one folder at once;
// - state.lock: flock, held while state.json is read, changed and rewritten, so tasks that start
//   at the same time all keep their entries.
// For a new expansion the sweep creates the run folder itself (create_run_folder,
// resolved_config.json), records it in state.json, and only then starts `smarl train --resume
// <run>` on it, which starts a folder without checkpoints from iteration 0. A rerun finds each
// expansion's folder through state.json (a changed value the sweep does not vary is an error),
// skips it when it is finished (done.json, see run_folder.h) and resumes it from its last
// checkpoint otherwise. A recorded folder that was deleted is started afresh. The locks need a file
// system with working flock (local disks, NFS, Lustre mounted with -o flock).
#pragma once

#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "core/config.h"
#include "experiments/experiment_spec.h"
#include "experiments/registries.h"

namespace smarl::experiments {

struct SweepOptions {
  int jobs = 1;                        // runs at a time
  std::optional<int> task;             // run only this expansion (a job-array task); jobs = 1
  std::vector<std::string> overrides;  // --set, applied before the sweep expands
  int cores = 0;                       // cores to share among the jobs (0: usable_cores())
  // plan_sweep validates a configuration-only env or algorithm without building it instead of
  // refusing it (for `smarl check`: such entries can be checked, not trained).
  bool accept_configuration_only = false;
  std::string smarl_binary;          // the `smarl` executable each run is started with
  std::vector<std::string> plugins;  // --plugin libraries, passed on to every run
  // Polled while runs train (core/stop_signals.h): a non-zero signal number starts no further run
  // and forwards SIGTERM to the running ones, which stop with a checkpoint (exit 75); rerunning
  // the sweep resumes them.
  std::function<int()> stop_signal = {};
};

struct SweepRun {
  int index = 0;
  std::string label;    // the swept values: "algo=informarl cost_weight=0.5 train.seed=1"
  ExperimentSpec spec;  // with the sweep's thread budget in train.num_threads
  core::Json resolved;  // spec.resolved()
};

struct SweepPlan {
  std::string name;
  std::string sweep_dir;
  int jobs = 1;             // min(SweepOptions::jobs, number of runs)
  int threads_per_run = 1;  // max(1, cores / jobs)
  std::vector<SweepRun> runs;
  std::vector<std::string> swept_keys;  // the sweep block's dotted paths ("train.seed", "algo")
  // The registries plan_sweep parsed with (they must outlive the plan): a finished run's
  // resolved_config.json is resolved again with them before it is compared, so that a run written
  // before a key with a default existed still counts as the same configuration.
  const Registries* registries = nullptr;
};

// Reads the experiment file (extends, --set), validates every expansion, builds each one's
// algorithm once (with one env, for its dimensions) so that what only the algorithm checks fails
// before any run starts, and gives each the thread budget: train.num_threads 0 ("one per usable
// core") becomes max(1, cores / jobs); an explicit value is kept. A configuration-only env or
// algorithm (registered without a factory) cannot train: an error unless
// SweepOptions::accept_configuration_only. Errors name the file; a task outside the sweep is a
// ConfigError on "--task".
SweepPlan plan_sweep(const std::string& file, const SweepOptions& options,
                     const Registries& registries);

struct SweepFailure {
  int index = 0;
  std::string label;
  std::string run_dir;
  std::string reason;  // "exit 2: smarl: error: ..." (the last line of the run's train.log)
};

struct SweepResult {
  int total = 0;
  int skipped = 0;    // finished before this call
  int completed = 0;  // finished by this call
  std::vector<SweepFailure> failed;
  int stopped = 0;     // runs that stopped on the forwarded signal with a checkpoint
  int stopped_by = 0;  // the signal that stopped the sweep (SweepOptions::stop_signal), or 0
  std::vector<std::string> run_dirs;  // by expansion index
};

// Runs the plan's unfinished runs (or only SweepOptions::task), SweepOptions::jobs at a time; each
// run's output goes to <run>/train.log. Progress lines go to `log`. A failed run does not stop the
// others. Throws core::Error when the locks are held (a whole sweep beside another sweep or its
// tasks, or two tasks on one expansion or run folder) or the experiment changed under a recorded
// run (sweep_state.h).
SweepResult run_sweep(const SweepPlan& plan, const SweepOptions& options, std::ostream& log);

// `smarl sweep --list`: one line per run with its state (finished, unfinished: started but without
// done.json, or not started) and its folder, after a summary line. Reads state.json without locks.
void list_sweep(const SweepPlan& plan, std::ostream& out);

// The expansion index of `smarl sweep --task TEXT`: a number, or "slurm" for the job array's
// SLURM_ARRAY_TASK_ID (`slurm_array_task_id`, null when the variable is not set). ConfigError on
// "--task" otherwise.
int parse_sweep_task(const std::string& text, const char* slurm_array_task_id);

}  // namespace smarl::experiments
