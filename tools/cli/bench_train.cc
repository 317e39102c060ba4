// smarl bench train EXP: the whole training loop's throughput for one experiment (collect, DGPPO's
// deterministic rollout, update), measured on separate short `smarl train` processes, one per
// case: every --nproc value (ranks on this machine, `train --nproc`) times every --blas-threads
// value (OPENBLAS_NUM_THREADS for the run; 0 keeps the environment's, i.e. smarl's default of one).
// Each case trains --iterations iterations (only the final checkpoint, one evaluation at the end)
// in a fresh temporary folder that is removed afterwards, and is read back from its metrics rows
// (iteration 0 left out as warm-up when there are more) and done.json: env steps per second of the
// loop (the steps of one iteration, over every rank, divided by the mean collect + update
// seconds), iterations per second, the phases, the BLAS threads the run had, and the ratio of both
// rates to the first case's; the networks' GFLOP per iteration (models/flop_counter.h) and the
// loop's GFLOP/s, per rank as a share of the 1-thread matmul GFLOP/s measured after the cases.
// --profile N adds each case's N costliest ops (experiments/op_profile.h; profiled runs are slower,
// so their timings are not the unprofiled loop's).
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <vector>

#include "core/atomic_file.h"
#include "core/blas_kernels.h"
#include "core/blas_threads.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/metrics.h"
#include "core/thread_pool.h"
#include "experiments/child_process.h"
#include "experiments/experiment_spec.h"
#include "tools/bench/bench_runner.h"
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
  int profile_top = 0;
};

// Removes the folder when the benchmark ends, also by an error.
struct RemovedAtExit {
  fs::path path;
  ~RemovedAtExit() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};

fs::path find_run(const fs::path& runs_dir) {
  for (const auto& entry : fs::recursive_directory_iterator(runs_dir)) {
    if (entry.path().filename() == "done.json") return entry.path().parent_path();
  }
  throw core::Error(runs_dir.string() + ": the run wrote no done.json");
}

// The mean of each time/* key (and of compute/gflop) over the training rows, without the first when
// there are more.
// The run's training rows (those with time/update), at least one.
std::vector<core::MetricsRow> training_rows(const fs::path& run) {
  std::vector<core::MetricsRow> rows;
  for (auto& row : core::read_jsonl_metrics((run / "metrics.jsonl").string())) {
    if (row.has("time/update")) rows.push_back(std::move(row));
  }
  if (rows.empty()) throw core::Error(run.string() + ": no training rows in metrics.jsonl");
  return rows;
}

// The first training row is the warm-up, left out when there are more.
size_t first_timed(const std::vector<core::MetricsRow>& rows) { return rows.size() > 1 ? 1 : 0; }

std::map<std::string, double> mean_phases(const std::vector<core::MetricsRow>& rows) {
  const size_t first = first_timed(rows);
  std::map<std::string, double> means;
  // Every phase the trainer and the algorithm time in every iteration (time/collect, time/update
  // and its parts); not the evaluations or anything else that runs only now and then.
  for (const auto& item : rows[first].items()) {
    const std::string& key = item.first;
    const bool every_row = std::all_of(rows.begin() + first, rows.end(),
                                       [&](const core::MetricsRow& r) { return r.has(key); });
    const bool timed = key.rfind("time/", 0) == 0 && key != "time/eval";
    if (!(timed || key == "compute/gflop") || !every_row) continue;
    double sum = 0.0;
    for (size_t i = first; i < rows.size(); ++i) sum += rows[i].get(key);
    means[key] = sum / static_cast<double>(rows.size() - first);
  }
  return means;
}

// Each timed iteration's collect + update seconds: a machine that changes speed within a run (a
// VM's host) shows as a spread here that the mean hides.
std::vector<double> iteration_seconds(const std::vector<core::MetricsRow>& rows) {
  std::vector<double> seconds;
  for (size_t i = first_timed(rows); i < rows.size(); ++i) {
    seconds.push_back(rows[i].get("time/collect") + rows[i].get("time/update"));
  }
  return seconds;
}

double median_of(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

Command add_bench_train(CLI::App& bench, const std::vector<std::string>* plugins) {
  auto options = std::make_shared<TrainBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "train",
      "Training-loop env steps/s and iterations/s of an experiment, per --nproc and "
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
  app->add_option("--profile", options->profile_top,
                  "Add each case's N costliest ops by self time (LibTorch's profiler; 0: none)")
      ->check(CLI::Range(0, 100000));
  return {app, [options, plugins](Registries& registries) {
            // A bad file or --set fails here, once, before any case runs.
            const std::string file = experiments::find_experiment_file(options->experiment);
            experiments::load_experiment(file, options->overrides, registries);
            std::string pattern = (fs::temp_directory_path() / "smarl_bench_train_XXXXXX").string();
            if (::mkdtemp(pattern.data()) == nullptr) {
              throw core::IoError(pattern + ": cannot create a temporary folder");
            }
            const RemovedAtExit scratch{pattern};

            nlohmann::json rows = nlohmann::json::array();
            const size_t cases = options->nproc.size() * options->blas_threads.size();
            for (const int nproc : options->nproc) {
              for (const int blas : options->blas_threads) {
                const std::string name =
                    "nproc" + std::to_string(nproc) + "_blas" + std::to_string(blas);
                const fs::path runs_dir = scratch.path / name;
                experiments::ChildSpec child;
                child.argv =
                    experiments::smarl_command(experiments::current_executable("smarl"), *plugins);
                for (const std::string& arg :
                     {std::string("train"), file, std::string("--no-progress")}) {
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
                const fs::path profile_file = scratch.path / (name + ".ops.json");
                if (options->profile_top > 0) {
                  child.argv.push_back("--profile-ops");
                  child.argv.push_back(profile_file.string());
                }
                if (blas > 0) child.env.emplace_back("OPENBLAS_NUM_THREADS", std::to_string(blas));
                // A case is its own run (or its own --nproc group), never a rank of the caller's.
                child.unset_env = core::launch_variables();
                if (const char* timeout = std::getenv("SMARL_DIST_TIMEOUT_S")) {
                  child.env.emplace_back("SMARL_DIST_TIMEOUT_S", timeout);
                }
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
                                    "): " + experiments::last_log_line(child.log_file));
                }
                const fs::path run = find_run(runs_dir);
                const auto done = core::Json::parse(core::read_file((run / "done.json").string()));
                const auto training = training_rows(run);
                const auto phases = mean_phases(training);
                const double iterations = done.at("iterations").get<double>();
                const double iteration_s = phases.at("time/collect") + phases.at("time/update");
                nlohmann::json row = {
                    {"nproc", nproc},
                    {"blas_threads", blas},
                    {"blas_threads_used", done.value("blas_threads", 0)},
                    {"iterations", iterations},
                    {"warmup_iterations_left_out", iterations > 1 ? 1 : 0},
                    {"env_steps_per_iteration", done.at("env_steps").get<double>() / iterations},
                    {"mean_collect_s", phases.at("time/collect")},
                    {"mean_update_s", phases.at("time/update")},
                    {"iteration_s", iteration_s},
                    {"iterations_per_s", 1.0 / iteration_s}};
                const std::vector<double> each = iteration_seconds(training);
                row["iteration_s_each"] = each;
                row["iteration_s_median"] = median_of(each);
                row["iteration_s_min"] = *std::min_element(each.begin(), each.end());
                if (phases.count("time/det_rollout")) {
                  row["mean_det_rollout_s"] = phases.at("time/det_rollout");
                }
                nlohmann::json mean_phase_s = nlohmann::json::object();
                for (const auto& [key, seconds] : phases) {
                  if (key.rfind("time/", 0) == 0) mean_phase_s[key] = seconds;
                }
                row["mean_phase_s"] = mean_phase_s;
                if (options->profile_top > 0) {
                  auto ops = core::Json::parse(core::read_file(profile_file.string()));
                  auto& list = ops.at("ops");
                  if (list.size() > static_cast<size_t>(options->profile_top)) {
                    list.erase(list.begin() + options->profile_top, list.end());
                  }
                  row["op_profile"] = ops;
                }
                row["env_steps_per_s"] = row["env_steps_per_iteration"].get<double>() / iteration_s;
                if (phases.count("compute/gflop")) {
                  // Rank 0's networks' FLOP (models/flop_counter.h); every rank does as much.
                  const double gflop = phases.at("compute/gflop") * nproc;
                  row["gflop_per_iteration"] = gflop;
                  row["gflops"] = gflop / iteration_s;
                }
                rows.push_back(row);
              }
            }
            for (auto& row : rows) {
              row["env_steps_per_s_ratio"] =
                  row["env_steps_per_s"].get<double>() / rows[0]["env_steps_per_s"].get<double>();
              row["iterations_per_s_ratio"] =
                  row["iterations_per_s"].get<double>() / rows[0]["iterations_per_s"].get<double>();
            }
            // The machine's roofline, measured on one thread after the cases (which ran alone):
            // LibTorch's and the BLAS's (left to OpenBLAS's default, one per CPU, this figure was
            // the machine's two-core matmul).
            torch::set_num_threads(1);
            core::limit_blas_threads(1);
            nlohmann::json matmul = nlohmann::json::object();
            double roofline = 0.0;
            for (int n : {256, 1024}) {
              const double gflops = bench::measure_matmul_gflops(n, 0.5);
              matmul["n=" + std::to_string(n)] = gflops;
              roofline = std::max(roofline, gflops);
            }
            for (auto& row : rows) {
              if (row.contains("gflops")) {
                // Per rank: the ranks share the iteration's work and each has a core.
                row["gflops_per_rank_over_matmul"] =
                    row["gflops"].get<double>() / row["nproc"].get<int>() / roofline;
              }
            }
            std::cout << nlohmann::json{{"benchmark", "train"},
                                        {"experiment", file},
                                        {"blas_kernels", core::blas_kernels()},
                                        {"matmul_gflops_1_thread", matmul},
                                        {"matmul_blas_threads", core::blas_threads()},
                                        {"overrides", options->overrides},
                                        {"usable_cpus", core::usable_cores()},
                                        {"results", rows}}
                             .dump(2)
                      << "\n";
            return 0;
          }};
}

}  // namespace smarl::cli
