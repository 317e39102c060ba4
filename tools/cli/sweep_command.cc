// smarl sweep EXP [--jobs J | --task K|slurm | --list | --count] [--set k=v]... : every expansion
// of the experiment's sweep block as a child `smarl train`, J at a time, or one expansion per task
// of a Slurm job array; rerunning it skips finished runs and resumes the others
// (experiments/sweep_runner.h).
#include <cstdlib>
#include <iostream>
#include <memory>

#include "core/stop_signals.h"
#include "experiments/child_process.h"
#include "experiments/experiment_spec.h"
#include "experiments/sweep_runner.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct SweepCommandOptions {
  std::string experiment;
  std::vector<std::string> overrides;
  int jobs = 1;
  std::string task;  // "" (all runs), an index, or "slurm"
  bool list = false;
  bool count = false;
};
}  // namespace

Command add_sweep_command(CLI::App& root, const std::vector<std::string>* plugins) {
  auto options = std::make_shared<SweepCommandOptions>();
  CLI::App* app = root.add_subcommand(
      "sweep",
      "Run every configuration of an experiment's sweep (resumable: finished runs are skipped)");
  app->add_option("experiment", options->experiment, "Experiment name or file")->required();
  auto* jobs = app->add_option("--jobs,-j", options->jobs,
                               "Runs at a time; each gets max(1, cores / jobs) threads")
                   ->check(CLI::Range(1, 1024));
  auto* task = app->add_option(
      "--task", options->task,
      "Run only expansion K (0-based), or 'slurm' for $SLURM_ARRAY_TASK_ID: one task of a job "
      "array; tasks run side by side on one sweep folder");
  auto* list = app->add_flag("--list", options->list,
                             "List the runs with their state (finished, unfinished, not started)");
  auto* count = app->add_flag("--count", options->count,
                              "Print the number of runs (the size of a job array), nothing else");
  task->excludes(jobs)->excludes(list)->excludes(count);
  list->excludes(count);
  app->add_option("--set", options->overrides, "Override a value: key.path=value (repeatable)");
  return {app, [options, plugins](Registries& registries) {
            experiments::SweepOptions sweep;
            sweep.jobs = options->jobs;
            sweep.overrides = options->overrides;
            if (!options->task.empty()) {
              sweep.task =
                  experiments::parse_sweep_task(options->task, std::getenv("SLURM_ARRAY_TASK_ID"));
            }
            sweep.smarl_binary = experiments::current_executable("smarl");
            sweep.plugins = *plugins;
            const std::string file = experiments::find_experiment_file(options->experiment);
            const auto plan = experiments::plan_sweep(file, sweep, registries);
            if (options->count) {
              std::cout << plan.runs.size() << "\n";
              return 0;
            }
            if (options->list) {
              experiments::list_sweep(plan, std::cout);
              return 0;
            }
            // SIGTERM / SIGINT: no new run; the running ones checkpoint and stop; exit 75.
            const core::StopSignals stop_signals;
            sweep.stop_signal = [] { return core::StopSignals::received(); };
            const auto result = experiments::run_sweep(plan, sweep, std::cout);
            if (!result.failed.empty()) return 1;
            return result.stopped_by != 0 ? core::kStoppedExitCode : 0;
          }};
}

}  // namespace smarl::cli
