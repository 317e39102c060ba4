#include "experiments/evaluate_run.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "core/atomic_file.h"
#include "core/blas_threads.h"
#include "core/errors.h"
#include "core/fnv1a.h"
#include "core/metrics.h"
#include "envs/video.h"
#include "experiments/checkpoint_averaging.h"
#include "experiments/checkpoint_manifest.h"
#include "experiments/report_numbers.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"

namespace smarl::experiments {

namespace fs = std::filesystem;
using core::Json;

namespace {

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), pattern, value);
  return buffer;
}

}  // namespace

// A short stable name for a list of overrides (FNV-1a of their text).
std::string overrides_tag(const std::vector<std::string>& overrides) {
  std::string text;
  for (const auto& assignment : overrides) text += assignment + "\n";
  const uint64_t hash = core::fnv1a(text);
  char buffer[17];
  std::snprintf(buffer, sizeof(buffer), "%08llx", static_cast<unsigned long long>(hash >> 32));
  return buffer;
}

std::string env_config_value(const core::Json& env, const char* key) {
  if (!env.contains(key)) return "-";
  const auto& value = env[key];
  if (value.is_number_float()) {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%.4g", value.get<double>());
    return buffer;
  }
  return value.dump();
}

Json eval_env_config(const Json& trained, const EvalRunOptions& options) {
  Json env = trained;
  if (options.agents > 0) {
    if (options.keep_density) {
      const double trained_agents = trained.at("num_agents").get<double>();
      const double ratio = options.agents / trained_agents;
      if (env.contains("area_size") && env["area_size"].is_number()) {
        env["area_size"] = env["area_size"].get<double>() * std::sqrt(ratio);
      }
      if (env.contains("num_obstacles") && env["num_obstacles"].is_number_integer()) {
        env["num_obstacles"] =
            static_cast<int>(std::lround(env["num_obstacles"].get<double>() * ratio));
      }
    }
    env["num_agents"] = options.agents;
  }
  if (options.obstacles >= 0) env["num_obstacles"] = options.obstacles;
  for (const auto& assignment : options.env_overrides) {
    try {
      core::apply_override(env, assignment);
    } catch (const core::ConfigError& e) {
      throw core::ConfigError("env." + e.path(), e.message());
    }
  }
  return env;
}

EvalSetup prepare_evaluation(const std::string& run_dir, const EvalRunOptions& options,
                             const Registries& registries) {
  if (options.keep_density && options.agents <= 0) {
    throw core::ConfigError("--keep-density", "needs --agents (the agent count to scale to)");
  }
  const ExperimentSpec spec = load_run_spec(run_dir, registries);
  const auto last = latest_checkpoint(run_dir);
  if (!last) throw core::CheckpointError(run_dir + ": the run has no checkpoint");
  EvalSetup setup;
  std::string checkpoint;
  if (options.averaged) {
    if (options.checkpoint >= 0) {
      throw core::ConfigError("--averaged", "evaluates RUN/averaged: give no --checkpoint");
    }
    const auto averaged = averaged_checkpoints(run_dir);  // throws if stale or damaged
    if (!averaged) {
      throw core::CheckpointError(run_dir + ": no averaged checkpoint (" + averaged_dir(run_dir) +
                                  "); run `smarl average` on its folder first");
    }
    setup.averaged_checkpoints = *averaged;
    setup.checkpoint = averaged->back();
    checkpoint = averaged_dir(run_dir);
  } else {
    setup.checkpoint = options.checkpoint >= 0 ? options.checkpoint : *last;
    checkpoint = intact_checkpoint_dir(run_dir, setup.checkpoint);
  }
  setup.env_config = eval_env_config(spec.env_config, options);
  const auto& env_entry = registries.envs.get(spec.env_id);
  env_entry.validate(setup.env_config, "env");
  const int threads = resolve_threads(spec.train.num_threads);
  core::limit_blas_threads(1);  // the cores are LibTorch's and the env pool's (core/blas_threads.h)
  setup.env = env_entry.make(setup.env_config, envs::EnvBuildOptions{options.episodes, threads});
  const algos::AlgoContext context{setup.env->spec(), spec.train.iterations,
                                   static_cast<uint64_t>(spec.train.seed), torch::kCPU};
  setup.algorithm = registries.algos.get(spec.algo_id).make(spec.algo_config, context);
  setup.algorithm->load(checkpoint);
  torch::set_num_threads(1);
  return setup;
}

std::string eval_json_path(const std::string& run_dir, int64_t checkpoint, int num_agents,
                           const EvalRunOptions& options) {
  return run_dir + (options.averaged ? "/eval/avg" : "/eval/ckpt") + std::to_string(checkpoint) +
         "_n" + std::to_string(num_agents) + "_ep" + std::to_string(options.episodes) +
         (options.obstacles >= 0 ? "_obs" + std::to_string(options.obstacles) : "") +
         (options.keep_density ? "_density" : "") +
         (options.env_overrides.empty() ? "" : "_set" + overrides_tag(options.env_overrides)) +
         (options.stochastic ? "_stochastic" : "") +
         (options.seed == EvalRunOptions{}.seed ? "" : "_seed" + std::to_string(options.seed)) +
         ".json";
}

std::optional<Json> read_saved_evaluation(const std::string& file, int64_t checkpoint, int episodes,
                                          const Json& env, uint64_t seed,
                                          const std::vector<int64_t>& averaged) {
  if (!fs::is_regular_file(file)) return std::nullopt;
  try {
    Json doc = Json::parse(core::read_file(file));
    if (!doc.contains("metrics") || !doc["metrics"].contains("normalized_cost"))
      return std::nullopt;
    if (doc.value("checkpoint", int64_t{-1}) != checkpoint ||
        doc.value("episodes", -1) != episodes || doc.value("env", Json()) != env ||
        doc.value("stochastic", true) || doc.value("seed", EvalRunOptions{}.seed) != seed ||
        doc.value("averaged_checkpoints", std::vector<int64_t>{}) != averaged) {
      return std::nullopt;
    }
    return doc;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

EvalRunResult evaluate_run(const std::string& run_dir, const EvalRunOptions& options,
                           const Registries& registries) {
  EvalSetup setup = prepare_evaluation(run_dir, options, registries);
  EvalRunResult result;
  result.checkpoint = setup.checkpoint;
  result.averaged_checkpoints = setup.averaged_checkpoints;
  result.env_config = setup.env_config;
  result.num_agents = setup.env->spec().num_agents;
  result.eval = evaluate_policy(*setup.algorithm, *setup.env,
                                EvalOptions{options.stochastic, options.seed, options.video_episodes,
                                            /*idle_baseline=*/true});

  core::MetricsRow row;
  result.eval.metrics.add_to(row, "");

  Json doc = {{"run", run_dir},
              {"checkpoint", result.checkpoint},
              {"env", result.env_config},
              {"episodes", options.episodes},
              {"stochastic", options.stochastic},
              {"seed", options.seed},
              {"metrics", row.to_json()},
              {"episode_rewards", result.eval.episode_rewards},
              {"episode_max_h", result.eval.episode_max_h},
              {"episode_safe_rates", result.eval.episode_safe_rates},
              {"episode_goal_rates", result.eval.episode_goal_rates},
              {"episode_idle_rewards", result.eval.episode_idle_rewards},
              {"first_unsafe_steps",
               {{"bin_edges", result.eval.metrics.first_unsafe_step_edges},
                {"unsafe_agents", result.eval.metrics.first_unsafe_step_counts}}}};
  if (options.averaged) doc["averaged_checkpoints"] = result.averaged_checkpoints;
  if (!result.eval.metrics.first_unsafe_goal_distance_counts.empty()) {
    doc["first_unsafe_goal_distances"] = {
        {"bin_lower_edges", kGoalDistanceEdges},
        {"unsafe_agents", result.eval.metrics.first_unsafe_goal_distance_counts},
        {"agent_step_shares", result.eval.metrics.goal_distance_step_shares}};
  }
  // Always present (null where the idle episodes cost nothing), so a reader can tell an
  // evaluation from before the figure existed.
  doc["metrics"]["normalized_cost"] = json_number(result.eval.normalized_cost);
  doc["metrics"]["idle_safe_rate"] = json_number(result.eval.idle_safe_rate);
  if (result.eval.metrics.mean_speed) {
    doc["metrics"]["mean_speed"] = *result.eval.metrics.mean_speed;
    doc["metrics"]["first_unsafe_speed"] = json_number(
        result.eval.metrics.first_unsafe_speed.value_or(std::numeric_limits<double>::quiet_NaN()));
  }
  result.json_path = eval_json_path(run_dir, result.checkpoint, result.num_agents, options);
  core::write_file_atomic(result.json_path, doc.dump(2) + "\n");
  for (size_t v = 0; v < result.eval.videos.size(); ++v) {
    const std::string video =
        run_dir + "/videos/" + (options.averaged ? "avg" : "") + std::to_string(result.checkpoint) +
        "/n" + std::to_string(result.num_agents) + "_epi" + (v < 10 ? "0" : "") +
        std::to_string(v) + "_reward" + format("%.3f", result.eval.episode_rewards[v]) + "_maxh" +
        format("%.3f", result.eval.episode_max_h[v]) + "_sr" +
        format("%.0f", 100 * result.eval.episode_safe_rates[v]) + ".mp4";
    fs::create_directories(fs::path(video).parent_path());
    envs::write_mp4(result.eval.videos[v], video);
    result.video_paths.push_back(video);
  }
  return result;
}

}  // namespace smarl::experiments
