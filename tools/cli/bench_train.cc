// smarl bench train EXP: the whole training loop's throughput for one experiment (collect, DGPPO's
// deterministic rollout, update), measured on separate short `smarl train` processes, one per
// case: every --nproc value (ranks on this machine, `train --nproc`) times every --blas-threads
// value (OPENBLAS_NUM_THREADS for the run; 0 keeps the environment's, i.e. smarl's default of one).
// Each case trains --iterations iterations without checkpoints, evaluating once at the end, in a
// temporary runs folder that is removed afterwards, and is read back from its done.json: env
// steps per second of the loop (the steps of one iteration, over every rank, divided by the mean
// collect + update seconds; evaluation excluded), iterations per second, the phases, and the ratio
// of both rates to the first case's.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/thread_pool.h"
#include "experiments/child_process.h"
#include "experiments/experiment_spec.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {

namespace fs = std::filesystem;

struct TrainBenchOptions {
  std::string experiment;
  std::vector<std::string> overrides;
  int iterations = 8;
  std::vector<int> nproc = {1};
  std::vector<int> blas_threads = {0};
};

// Removes the folder when the benchmark ends, also by an error.
struct RemovedAtExit {
  fs::path path;
  ~RemovedAtExit() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};

std::string last_line(const std::string& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

core::Json read_done(const fs::path& runs_dir) {
  for (const auto& entry : fs::recursive_directory_iterator(runs_dir)) {
    if (entry.path().filename() == "done.json") {
      return core::Json::parse(core::read_file(entry.path().string()));
    }
  }
  throw core::Error(runs_dir.string() + ": the run wrote no done.json");
}

}  // namespace

Command add_bench_train(CLI::App& bench, const std::vector<std::string>* plugins) {
  auto options = std::make_shared<TrainBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "train", "Training-loop env steps/s and iterations/s of an experiment, per --nproc and "
               "--blas-threads");
  app->add_option("experiment", options->experiment, "Experiment name or file")->required();
  app->add_option("--set", options->overrides, "Override a value: key.path=value (repeatable)");
  app->add_option("--iterations", options->iterations, "Training iterations per case")
      ->check(CLI::Range(1, 100000));
  app->add_option("--nproc", options->nproc, "Ranks on this machine (repeatable)")
      ->check(CLI::Range(1, 1024));
  app->add_option("--blas-threads", options->blas_threads,
                  "OPENBLAS_NUM_THREADS per run, 0: as set (smarl's default 1) (repeatable)")
      ->check(CLI::Range(0, 1024));
  return {app, [options, plugins](Registries& registries) {
            // A bad file or --set fails here, once, before any case runs.
            const std::string file = experiments::find_experiment_file(options->experiment);
            experiments::load_experiment(file, options->overrides, registries);
            const RemovedAtExit scratch{fs::temp_directory_path() /
                                        ("smarl_bench_train_" + std::to_string(::getpid()))};
            fs::remove_all(scratch.path);
            fs::create_directories(scratch.path);

            nlohmann::json rows = nlohmann::json::array();
            const size_t cases = options->nproc.size() * options->blas_threads.size();
            for (const int nproc : options->nproc) {
              for (const int blas : options->blas_threads) {
                const std::string name = "nproc" + std::to_string(nproc) + "_blas" + std::to_string(blas);
                const fs::path runs_dir = scratch.path / name;
                experiments::ChildSpec child;
                child.argv = {experiments::current_executable("smarl")};
                for (const auto& plugin : *plugins) {
                  child.argv.push_back("--plugin");
                  child.argv.push_back(plugin);
                }
                for (const std::string& arg : {std::string("train"), file, std::string("--no-progress")}) {
                  child.argv.push_back(arg);
                }
                std::vector<std::string> sets = options->overrides;
                sets.push_back("train.iterations=" + std::to_string(options->iterations));
                sets.push_back("train.eval_every=0");
                sets.push_back("train.save_every=0");
                sets.push_back("train.runs_dir=" + runs_dir.string());
                for (const auto& value : sets) {
                  child.argv.push_back("--set");
                  child.argv.push_back(value);
                }
                if (nproc > 1) {
                  child.argv.push_back("--nproc");
                  child.argv.push_back(std::to_string(nproc));
                }
                if (blas > 0) child.env.emplace_back("OPENBLAS_NUM_THREADS", std::to_string(blas));
                child.log_file = (scratch.path / (name + ".log")).string();
                std::cerr << "bench train: case " << rows.size() + 1 << "/" << cases << ": "
                          << nproc << " rank(s), BLAS threads "
                          << (blas > 0 ? std::to_string(blas) : std::string("as set")) << ", "
                          << options->iterations << " iterations\n"
                          << std::flush;
                const auto exit = experiments::run_child(child);
                if (exit.exit_code != 0) {
                  throw core::Error("bench train: the case with " + std::to_string(nproc) +
                                    " rank(s) failed (" + experiments::describe_exit(exit) +
                                    "): " + last_line(child.log_file));
                }
                const auto done = read_done(runs_dir);
                const double iterations = done.at("iterations").get<double>();
                const double iteration_s =
                    done.at("mean_collect_s").get<double>() + done.at("mean_update_s").get<double>();
                nlohmann::json row = {
                    {"nproc", nproc},
                    {"blas_threads", blas},
                    {"iterations", iterations},
                    {"env_steps_per_iteration", done.at("env_steps").get<double>() / iterations},
                    {"mean_collect_s", done.at("mean_collect_s")},
                    {"mean_update_s", done.at("mean_update_s")},
                    {"iteration_s", iteration_s},
                    {"iterations_per_s", 1.0 / iteration_s}};
                if (done.contains("mean_det_rollout_s")) row["mean_det_rollout_s"] = done["mean_det_rollout_s"];
                row["env_steps_per_s"] = row["env_steps_per_iteration"].get<double>() / iteration_s;
                rows.push_back(row);
              }
            }
            for (auto& row : rows) {
              row["env_steps_per_s_ratio"] =
                  row["env_steps_per_s"].get<double>() / rows[0]["env_steps_per_s"].get<double>();
              row["iterations_per_s_ratio"] =
                  row["iterations_per_s"].get<double>() / rows[0]["iterations_per_s"].get<double>();
            }
            std::cout << nlohmann::json{{"benchmark", "train"},
                                        {"experiment", file},
                                        {"overrides", options->overrides},
                                        {"usable_cpus", core::usable_cores()},
                                        {"results", rows}}
                             .dump(2)
                      << "\n";
            return 0;
          }};
}

}  // namespace smarl::cli
