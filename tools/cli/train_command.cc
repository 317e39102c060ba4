// smarl train EXP [--set k=v]... | smarl train --resume RUN   [--nproc N]
// With RANK/WORLD_SIZE/MASTER_ADDR/MASTER_PORT (or Slurm's / Open MPI's rank variables) set for
// several processes, they train one run data-parallel (core/distributed.h, experiments/trainer.h);
// --nproc N starts such N processes on this machine itself (experiments/local_ranks.h).
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <memory>

#include "core/distributed.h"
#include "core/stop_signals.h"
#include "experiments/child_process.h"
#include "experiments/experiment_spec.h"
#include "experiments/local_ranks.h"
#include "experiments/trainer.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct TrainCommandOptions {
  std::string experiment;
  std::vector<std::string> overrides;
  std::string resume;
  bool no_progress = false;
  int nproc = 1;
  std::string profile_ops;
};

// What every rank of `--nproc` runs: this binary with the same plugins and train arguments.
std::vector<std::string> rank_command(const TrainCommandOptions& options,
                                      const std::vector<std::string>& plugins) {
  auto argv = experiments::smarl_command(experiments::current_executable("smarl"), plugins);
  argv.push_back("train");
  if (!options.experiment.empty()) argv.push_back(options.experiment);
  for (const auto& value : options.overrides) {
    argv.push_back("--set");
    argv.push_back(value);
  }
  if (!options.resume.empty()) {
    argv.push_back("--resume");
    argv.push_back(options.resume);
  }
  if (options.no_progress) argv.push_back("--no-progress");
  if (!options.profile_ops.empty()) {
    argv.push_back("--profile-ops");
    argv.push_back(options.profile_ops);
  }
  return argv;
}

void print_eval(const char* label, const experiments::EpisodeMetrics& m) {
  std::printf("%s: reward %.4f (min %.4f, max %.4f), violation %.4f, safe rate %.4f", label,
              m.reward, m.reward_min, m.reward_max, m.violation, m.safe_rate);
  if (m.goal_rate && m.goal_rate_agent_radius) {
    std::printf(", goal rate %.4f (agent radius %.4f)", *m.goal_rate, *m.goal_rate_agent_radius);
  }
  std::printf("\n");
}
}  // namespace

Command add_train_command(CLI::App& root, const std::vector<std::string>* plugins) {
  auto options = std::make_shared<TrainCommandOptions>();
  CLI::App* app = root.add_subcommand("train", "Train an experiment (or resume a run)");
  app->add_option("experiment", options->experiment, "Experiment name or file");
  app->add_option("--set", options->overrides, "Override a value: key.path=value (repeatable)");
  app->add_option("--resume", options->resume, "Continue a run folder from its last checkpoint");
  app->add_flag("--no-progress", options->no_progress, "Plain periodic lines even on a terminal");
  app->add_option(
      "--nproc", options->nproc,
      "Train data-parallel as N processes on this machine, each on its share of the CPUs");
  app->add_option("--profile-ops", options->profile_ops,
                  "Write LibTorch's op profile of every iteration but the first to this JSON file");
  return {
      app, [options, plugins](Registries& registries) {
        experiments::ExperimentSpec spec;
        if (!options->resume.empty()) {
          if (!options->experiment.empty() || !options->overrides.empty()) {
            throw core::Error("--resume takes the run's own config; drop the experiment and --set");
          }
          spec = experiments::load_run_spec(options->resume, registries);
        } else {
          if (options->experiment.empty())
            throw core::Error("train needs an experiment (or --resume RUN)");
          const std::string file = experiments::find_experiment_file(options->experiment);
          spec = experiments::load_experiment(file, options->overrides, registries);
          if (!spec.sweep.empty()) {
            std::cerr << "smarl: note: " << file
                      << " has a sweep; train runs its first configuration only\n";
          }
        }
        if (options->nproc != 1) {  // the configuration is checked above, before any rank starts
          experiments::LocalRanksConfig ranks;
          ranks.num_ranks = options->nproc;
          ranks.argv = rank_command(*options, *plugins);
          return experiments::run_local_ranks(ranks, std::cout);
        }
        experiments::TrainOptions train_options;
        train_options.stop_signal = [] { return core::StopSignals::received(); };
        train_options.resume_dir = options->resume;
        train_options.show_progress = !options->no_progress;
        train_options.profile_ops_file = options->profile_ops;
        const auto launch =
            core::read_launch_info([](const char* name) { return std::getenv(name); });
        if (launch.world_size > 1) {
          std::cout << "rank " << launch.rank << " of " << launch.world_size << " ("
                    << launch.source << "): joining the group at " << launch.master_addr << ":"
                    << launch.master_port << " (waiting up to " << launch.timeout_s
                    << " s for the other ranks)\n"
                    << std::flush;
          train_options.communicator =
              core::Communicator::connect(launch, std::chrono::seconds(launch.timeout_s));
        }
        // SIGTERM / SIGINT from here on: finish the iteration, write a checkpoint, exit 75
        // (resumable). Not before: a rank still joining its group ends at once, as it did,
        // rather than wait for a group that one stopped rank never joins.
        const core::StopSignals stop_signals;
        const auto result = experiments::train(spec, registries, train_options, std::cout);
        if (result.stopped_by != 0) return core::kStoppedExitCode;
        if (launch.rank > 0) return 0;  // rank 0 reports the run
        if (result.initial_eval.episodes > 0) print_eval("initial eval", result.initial_eval);
        print_eval("final eval", result.final_eval);
        std::cout << result.run_dir << "\n";
        return 0;
      }};
}

}  // namespace smarl::cli
