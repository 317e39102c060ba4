// smarl sweep EXP [--jobs J] [--set k=v]... : every expansion of the experiment's sweep block as a
// child `smarl train`, J at a time; rerunning it skips finished runs and resumes the others
// (experiments/sweep_runner.h).
#include <iostream>
#include <memory>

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
};
}  // namespace

Command add_sweep_command(CLI::App& root, const std::vector<std::string>* plugins) {
  auto options = std::make_shared<SweepCommandOptions>();
  CLI::App* app = root.add_subcommand(
      "sweep", "Run every configuration of an experiment's sweep (resumable: finished runs are skipped)");
  app->add_option("experiment", options->experiment, "Experiment name or file")->required();
  app->add_option("--jobs,-j", options->jobs, "Runs at a time; each gets max(1, cores / jobs) threads")
      ->check(CLI::Range(1, 1024));
  app->add_option("--set", options->overrides, "Override a value: key.path=value (repeatable)");
  return {app, [options, plugins](Registries& registries) {
            experiments::SweepOptions sweep;
            sweep.jobs = options->jobs;
            sweep.overrides = options->overrides;
            sweep.smarl_binary = experiments::current_executable("smarl");
            sweep.plugins = *plugins;
            const std::string file = experiments::find_experiment_file(options->experiment);
            const auto plan = experiments::plan_sweep(file, sweep, registries);
            const auto result = experiments::run_sweep(plan, sweep, std::cout);
            return result.failed.empty() ? 0 : 1;
          }};
}

}  // namespace smarl::cli
