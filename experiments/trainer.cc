#include "experiments/trainer.h"

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>

#include "core/atomic_file.h"
#include "core/blas_threads.h"
#include "core/errors.h"
#include "core/fnv1a.h"
#include "core/metrics.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/stop_signals.h"
#include "core/thread_pool.h"
#include "core/timer.h"
#include "experiments/checkpoint_manifest.h"
#include "experiments/evaluate.h"
#include "experiments/op_profile.h"
#include "experiments/rank_sync.h"
#include "experiments/run_folder.h"
#include "models/flop_counter.h"

namespace smarl::experiments {

namespace fs = std::filesystem;

namespace {

torch::Device parse_device(const std::string& text) {
  try {
    torch::Device device(text);
    if (device.is_cuda() && !torch::cuda::is_available()) {
      throw core::ConfigError("train.device",
                              "\"" + text + "\": this LibTorch build has no CUDA device");
    }
    return device;
  } catch (const c10::Error&) {
    throw core::ConfigError("train.device", "\"" + text + "\" is not a device (cpu, cuda, cuda:1)");
  }
}

// Drops the rows of iterations >= `from` (written after the checkpoint a resumed run restarts
// from) so that every iteration appears once.
void truncate_metrics(const std::string& run_dir, int64_t from) {
  const std::string jsonl = run_dir + "/metrics.jsonl";
  if (!fs::exists(jsonl)) return;
  std::string kept_jsonl;
  std::vector<core::MetricsRow> kept;
  for (const auto& row : core::read_jsonl_metrics(jsonl)) {
    if (row.has("iteration") && row.get("iteration") >= from) continue;
    kept_jsonl += row.to_json().dump() + "\n";
    kept.push_back(row);
  }
  core::write_file_atomic(jsonl, kept_jsonl);
  fs::remove(run_dir + "/metrics.csv");
  core::CsvSink csv(run_dir + "/metrics.csv");
  for (const auto& row : kept) csv.write(row);
}

core::ProgressBar::Figures progress_figures(const core::MetricsRow& last_eval) {
  core::ProgressBar::Figures figures;
  for (const char* key :
       {"eval/reward", "eval/violation", "eval/safe_rate", "eval/goal_rate_agent_radius"}) {
    if (last_eval.has(key)) figures.emplace_back(std::string(key).substr(5), last_eval.get(key));
  }
  return figures;
}

}  // namespace

int resolve_threads(int num_threads) {
  return num_threads > 0 ? num_threads : core::usable_cores();
}

ExperimentSpec load_run_spec(const std::string& run_dir, const Registries& registries) {
  const std::string file = run_dir + "/resolved_config.json";
  try {
    return parse_experiment(read_resolved_config(run_dir), registries);
  } catch (const core::ConfigError& e) {
    throw e.in_file(file);
  }
}

namespace {

// The resolved configuration without train.num_threads (nodes may differ in cores).
uint64_t configuration_hash(const ExperimentSpec& spec) {
  core::Json resolved = spec.resolved();
  resolved["train"].erase("num_threads");
  return core::fnv1a(resolved.dump());
}

}  // namespace

TrainResult train(const ExperimentSpec& spec, const Registries& registries,
                  const TrainOptions& options, std::ostream& log) {
  const auto& env_entry = registries.envs.get(spec.env_id);
  const auto& algo_entry = registries.algos.get(spec.algo_id);
  if (!algo_entry.make) {
    throw core::Error("algorithm '" + spec.algo_id + "' is configuration-only and cannot train");
  }
  const auto& ranks = options.communicator;
  const int rank = ranks ? ranks->rank() : 0;
  const int world = ranks ? ranks->world_size() : 1;
  const bool writer = rank == 0;  // evaluates and writes the run folder
  if (ranks) {
    stop_unless_ranks_agree(*ranks, configuration_hash(spec), "configuration",
                            "every rank must train the same experiment with the same --set values");
  }
  const torch::Device device = parse_device(spec.train.device);
  const int threads = resolve_threads(spec.train.num_threads);
  core::limit_blas_threads(1);  // the cores are LibTorch's and the env pool's (core/blas_threads.h)
  auto train_env =
      env_entry.make(spec.env_config, envs::EnvBuildOptions{spec.train.num_envs, threads});
  auto eval_env = writer ? env_entry.make(spec.env_config,
                                          envs::EnvBuildOptions{spec.train.eval_episodes, threads})
                         : nullptr;
  const auto env_spec = train_env->spec();
  algos::AlgoContext context{
      env_spec, spec.train.iterations, static_cast<uint64_t>(spec.train.seed),
      device,   spec.train.num_envs,   ranks};
  auto algorithm = algo_entry.make(spec.algo_config, context);

  TrainResult result;
  int64_t start = 0;
  double env_steps = 0, wall_offset = 0;
  if (!options.resume_dir.empty()) {
    result.run_dir = options.resume_dir;
    // The newest intact checkpoint (experiments/checkpoint_manifest.h); damaged ones are named.
    bool resumed = false;
    for (const int64_t iteration : checkpoints_newest_first(result.run_dir)) {
      const std::string dir = checkpoint_dir(result.run_dir, iteration);
      if (const auto damage = checkpoint_damage(dir)) {
        log << "smarl: warning: checkpoint " << iteration << " is damaged (" << *damage
            << "): trying the one before\n";
        continue;
      }
      algorithm->load(dir);
      const auto state = core::Json::parse(core::read_file(dir + "/trainer_state.json"));
      start = state.at("iteration").get<int64_t>();
      env_steps = state.at("env_steps").get<double>();
      wall_offset = state.at("wall_time").get<double>();
      log << "resuming " << result.run_dir << " from iteration " << start << "\n";
      resumed = true;
      break;
    }
    if (!resumed) {
      log << "no intact checkpoint in " << result.run_dir << ": starting it from iteration 0\n";
    }
  }
  if (ranks) {
    // A fresh run on one rank and a resumed one on another, or ranks that saw different
    // checkpoints, would run different numbers of iterations.
    const std::string how =
        (options.resume_dir.empty() ? "fresh|" : "resumed|") + std::to_string(start);
    stop_unless_ranks_agree(*ranks, core::fnv1a(how), "start (fresh or resumed, and the iteration)",
                            "every rank must get the same --resume RUN and see its checkpoints");
  }
  // Only now (the checkpoint loaded, the ranks agreed) does rank 0 touch the run folder.
  if (writer && options.resume_dir.empty()) {
    result.run_dir = create_run_folder(spec);
    core::write_file_atomic(result.run_dir + "/resolved_config.json",
                            spec.resolved().dump(2) + "\n");
  } else if (writer) {
    fs::remove(done_marker_path(result.run_dir));  // unfinished until this call completes
    truncate_metrics(result.run_dir, start);
    // Nothing reads what an interrupted write left; the resumed run rewrites what it was for.
    core::remove_interrupted_writes(result.run_dir);
    core::remove_interrupted_writes(result.run_dir + "/checkpoints");
  }
  if (ranks) {
    ranks->broadcast(algorithm->parameters(), 0);
    log << "rank " << rank << " of " << world << ": " << spec.train.num_envs << " envs";
  }
  if (writer) {
    log << (ranks ? "; " : "") << "run folder: " << result.run_dir;
  } else {
    log << "; rank 0 writes the run folder";
  }
  log << "\n" << std::flush;

  core::MultiSink sink;
  if (writer) {
    sink.add(std::make_unique<core::JsonlSink>(result.run_dir + "/metrics.jsonl"));
    sink.add(std::make_unique<core::CsvSink>(result.run_dir + "/metrics.csv"));
  }
  std::ostream discard(nullptr);  // the other ranks show no progress: rank 0's is the run's
  core::ProgressBar progress(spec.train.iterations, core::ProgressConfig{"train", "it", 30.0, 0.2},
                             writer ? log : discard,
                             writer && options.show_progress && core::stdout_is_terminal());
  progress.restart_clock(start);
  const core::Stopwatch clock;
  const auto seed = static_cast<uint64_t>(spec.train.seed);
  const int64_t steps_per_iteration = int64_t{spec.train.num_envs} * env_spec.max_steps * world;
  core::MetricsRow last_eval;
  core::MetricsRow final_row;
  OpProfile op_profile;

  // The state at the start of iteration `it` (after `it` updates): what --resume restarts from.
  const auto save_checkpoint = [&](int64_t it) {
    const double wall = wall_offset + clock.seconds();
    core::write_dir_atomic(checkpoint_dir(result.run_dir, it), [&](const std::string& tmp) {
      algorithm->save(tmp);
      core::write_file_atomic(
          tmp + "/trainer_state.json",
          core::Json{{"iteration", it}, {"env_steps", env_steps}, {"wall_time", wall}}.dump());
      write_checkpoint_manifest(tmp);  // last: a checkpoint without it is an old one
    });
  };
  // Whether to stop after this iteration: the signal, agreed by every rank (any rank's counts).
  const auto stop_signal = [&]() -> int {
    const int signal = options.stop_signal ? options.stop_signal() : 0;
    if (!ranks) return signal;
    auto any = torch::tensor({signal != 0 ? 1.0 : 0.0}, torch::kFloat64);
    ranks->average({any});
    if (any.item<double>() == 0.0) return 0;
    return signal != 0 ? signal : SIGTERM;  // a rank without its own signal stops on another's
  };

  for (int64_t it = start; it <= spec.train.iterations; ++it) {
    const bool last = it == spec.train.iterations;
    core::MetricsRow row;
    row.set("iteration", static_cast<double>(it));
    torch::set_num_threads(1);  // rollout-sized network calls run fastest on one thread
    if (writer && (last || (spec.train.eval_every > 0 && it % spec.train.eval_every == 0))) {
      const core::Stopwatch eval_clock;
      const auto eval = evaluate_policy(*algorithm, *eval_env, EvalOptions{false, seed, 0});
      eval.metrics.add_to(row, "eval/");
      eval.metrics.add_to(last_eval, "eval/");
      row.set("time/eval", eval_clock.seconds());
      // The env steps the evaluated policy was trained on (env_steps also counts this
      // iteration's collection, which happens after the evaluation).
      row.set("trained_env_steps", env_steps);
      if (it == 0) result.initial_eval = eval.metrics;
      if (last) result.final_eval = eval.metrics;
    }
    const bool resumed_here = !options.resume_dir.empty() && it == start && start > 0;
    if (writer && !resumed_here &&
        (last || (spec.train.save_every > 0 && it % spec.train.save_every == 0))) {
      save_checkpoint(it);
    }
    if (!last) {
      // Env b of rank r is global env r·B + b: the ranks' episodes never repeat one another's.
      const uint64_t num_envs = static_cast<uint64_t>(spec.train.num_envs);
      std::vector<uint64_t> seeds(num_envs);
      for (uint64_t b = 0; b < num_envs; ++b) {
        const uint64_t global = static_cast<uint64_t>(rank) * num_envs + b;
        seeds[b] = core::derive_seed(seed, "train_env",
                                     static_cast<uint64_t>(it) * num_envs * world + global);
      }
      const bool profiled = !options.profile_ops_file.empty() && it > start;
      if (profiled) op_profile.start();
      const double flop_before = models::counted_flop();
      const double collectives_before = ranks ? ranks->seconds_in_collectives() : 0.0;
      algorithm->begin_iteration(it);
      const core::Stopwatch collect_clock;
      const auto rollout = algorithm->collect(*train_env, seeds);
      const double collect_s = collect_clock.seconds();
      // The stochastic training episodes' figures (what the update sees).
      const auto collected =
          compute_episode_metrics(rollout.rewards.transpose(0, 1), rollout.costs.transpose(0, 1));
      // Over every rank's episodes (equal counts, so the mean of the ranks' means).
      auto figures = torch::tensor({collected.reward, collected.violation, collected.safe_rate},
                                   torch::kFloat64);
      if (ranks) ranks->average({figures});
      row.set("rollout/reward", figures[0].item<double>())
          .set("rollout/violation", figures[1].item<double>())
          .set("rollout/safe_rate", figures[2].item<double>());
      torch::set_num_threads(threads);
      const core::Stopwatch update_clock;
      const auto update = algorithm->update(rollout, it, *train_env);
      const double update_s = update_clock.seconds();
      row.set("time/collect", collect_s).set("time/update", update_s);
      // This iteration's seconds in collectives (the gradient averages and broadcasts of the
      // update, the rollout figures' mean), waiting for the other ranks included.
      if (ranks) row.set("time/collectives", ranks->seconds_in_collectives() - collectives_before);
      if (profiled) op_profile.stop();
      // The networks' work this iteration (models/flop_counter.h) and its rate over the loop.
      const double gflop = (models::counted_flop() - flop_before) * 1e-9;
      row.set("compute/gflop", gflop).set("compute/gflops", gflop / (collect_s + update_s));
      // Each rank's losses are of its own minibatches: the row logs their mean over the ranks.
      const auto logged = ranks ? average_over_ranks(update, *ranks) : update;
      for (const auto& [key, value] : logged.items()) row.set(key, value);
      env_steps += static_cast<double>(steps_per_iteration);
    }
    row.set("env_steps", env_steps)
        .set("extra_env_steps",
             env_steps * static_cast<double>(algorithm->extra_rollouts_per_update()))
        .set("wall_time", wall_offset + clock.seconds());
    if (writer) sink.write(row);
    if (last) final_row = row;
    if (!last) progress.update(it + 1, progress_figures(last_eval));
    if (!last) {
      if (const int signal = stop_signal()) {
        if (writer) save_checkpoint(it + 1);
        result.stopped_by = signal;
        result.stopped_at = it + 1;
        break;
      }
    }
  }
  progress.finish();
  if (result.stopped_by != 0) {
    log << "stopped by " << core::stop_signal_name(result.stopped_by) << " after iteration "
        << result.stopped_at - 1 << ": checkpoint " << result.stopped_at
        << " written; continue with"
        << " smarl train --resume " << result.run_dir << "\n"
        << std::flush;
    return result;
  }
  result.iterations = spec.train.iterations;
  if (ranks) {
    check_ranks_in_sync(*ranks, algorithm->parameters());
    log << "rank " << rank << " of " << world << ": networks equal rank 0's after "
        << spec.train.iterations << " iterations\n"
        << std::flush;
  }
  if (!writer) return result;
  if (!options.profile_ops_file.empty()) {
    core::write_file_atomic(options.profile_ops_file, op_profile.table().dump(2) + "\n");
  }
  core::Json done = {{"iterations", spec.train.iterations}};
  for (const auto& [key, value] : final_row.items()) {
    if (key == "env_steps" || key == "wall_time" || key.rfind("eval/", 0) == 0) done[key] = value;
  }
  // Where the time went: the mean seconds per training iteration of each timed part (over every
  // metrics row, so a resumed run counts its earlier calls too) and the env steps per second.
  std::map<std::string, std::pair<double, int>> timed;
  for (const auto& row : core::read_jsonl_metrics(result.run_dir + "/metrics.jsonl")) {
    if (!row.has("time/update")) continue;  // the final evaluation row
    for (const auto& [key, value] : row.items()) {
      if (key.rfind("time/", 0) == 0 && key != "time/eval") {
        timed[key].first += value;
        ++timed[key].second;
      }
    }
  }
  for (const auto& [key, sum] : timed)
    done["mean_" + key.substr(5) + "_s"] = sum.first / sum.second;
  if (final_row.get("wall_time") > 0) {
    done["env_steps_per_s"] = final_row.get("env_steps") / final_row.get("wall_time");
  }
  if (core::blas_threads() > 0) done["blas_threads"] = core::blas_threads();  // what OpenBLAS ran
  core::write_file_atomic(done_marker_path(result.run_dir), done.dump(2) + "\n");
  return result;
}

}  // namespace smarl::experiments
