// smarl bench env --env ID: env-steps/s and agent-steps/s of one env over a grid of batch sizes B,
// agent counts N and stepping threads, plus (LiDAR envs only) the share of a step spent in LiDAR
// ray casts.
//
// Scaling: the reference's arenas (1.5 x 1.5 with 3 obstacles, 1 x 1 for MPECorridor and
// MPEConnectSpread) cannot hold more than a few dozen agents, so for N > 8 the arena side grows as
// sqrt(N / 8) times the env's default and the obstacle count (where the env has one) as 3 N / 8,
// keeping the density of the env with 8 agents. A config the env rejects (ConfigError) is reported
// as skipped.
//
// Episodes: by default a case steps one batch for --min-time seconds from one reset, so a large B
// measures only the first few steps of an episode and a small B thousands of steps past its end
// (no env resets itself): where the cost of a step depends on the state (contacts in the Bullet
// envs), B = 1 and B = 4096 then measure different states. --episodes K steps exactly K whole
// episodes per case instead, each from a reset with new seeds (the resets are not timed), so every
// B measures the same distribution of states. Envs whose config has "substeps" (the Bullet envs)
// also report microseconds per Bullet substep per env.
//
// Rounds: --rounds R (with --episodes) builds every case's envs first and then steps them in
// turn, R times: each case's K episodes in round 1, then each case's in round 2, ... (timed with a
// stopwatch, resets not timed), after one untimed episode of each. A case's figures are its median
// over the rounds, and a case with more threads than the grid's first thread count also gets its
// speed-up over that case (same B and N) round by round. On a machine whose speed drifts over
// seconds, as shared VMs do, a case run after another measures another machine; alternated,
// neighbouring rounds see the same speed.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>

#include <torch/torch.h>

#include "core/errors.h"
#include "core/timer.h"
#include "envs/lidar/lidar_vec_env.h"
#include "tools/bench/bench_runner.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct EnvBenchOptions {
  std::string env = "LidarSpread";
  std::vector<int> batch = {1, 32, 128, 1024};
  std::vector<int> agents = {3, 8, 64, 512};
  std::vector<int> threads = {1, 2};
  double min_time_s = 0.05;
  int episodes = 0;              // > 0: exactly this many whole episodes per case
  int rounds = 0;                // > 0: cases alternated, this many rounds (needs episodes)
  int64_t max_agents = 1 << 20;  // skip cases with B x N above this
};

core::Json scaled_config(core::Json config, int n) {
  config["num_agents"] = n;
  if (n > 8) {
    if (config.contains("area_size")) {
      config["area_size"] = config["area_size"].get<double>() * std::sqrt(n / 8.0);
    }
    if (config.contains("num_obstacles")) {
      config["num_obstacles"] =
          static_cast<int>(std::lround(config["num_obstacles"].get<int>() * n / 8.0));
    }
  }
  return config;
}

// Seconds per call of fn, repeated for at least min_time_s.
template <class Fn>
double seconds_per_call(Fn&& fn, double min_time_s) {
  fn();  // warm up
  core::Stopwatch watch;
  int calls = 0;
  do {
    fn();
    ++calls;
  } while (watch.seconds() < min_time_s);
  return watch.seconds() / calls;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// One (threads, N, B) case of a grid: its env, actions and the seeds of its next reset.
struct EnvCase {
  nlohmann::json labels;
  core::Json config;
  std::unique_ptr<envs::VecEnv> env;
  torch::Tensor actions;  // [B,N,A], the same at every step
  uint64_t next_seed = 1000;
  int batch = 0;

  void reset_all() {
    std::vector<uint64_t> seeds(batch);
    for (auto& seed : seeds) seed = next_seed++;
    env->reset(seeds);
  }
  // Seconds stepping `episodes` whole episodes, each from a reset (not timed).
  double time_episodes(int episodes) {
    double seconds = 0;
    for (int e = 0; e < episodes; ++e) {
      reset_all();
      core::Stopwatch watch;
      for (int64_t t = 0; t < env->spec().max_steps; ++t) {
        auto result = env->step(actions);
        benchmark::DoNotOptimize(result.reward.data_ptr());
      }
      seconds += watch.seconds();
    }
    return seconds;
  }
};

// One case of the grid; skipped (no env, the reason in labels["skipped"]) above --max-agents or
// where the env rejects its config.
EnvCase make_case(const EnvBenchOptions& o, const envs::EnvEntry& entry, int threads, int n,
                  int b) {
  EnvCase c;
  c.batch = b;
  c.labels = {{"env", o.env}, {"B", b}, {"N", n}, {"threads", threads}};
  if (static_cast<int64_t>(b) * n > o.max_agents) {
    c.labels["skipped"] = "B x N above --max-agents";
    return c;
  }
  c.config = scaled_config(entry.defaults(), n);
  try {
    entry.validate(c.config, "env");
    c.env = entry.make(c.config, envs::EnvBuildOptions{b, threads});
  } catch (const core::ConfigError& e) {
    c.labels["skipped"] = e.what();
    return c;
  }
  for (const char* key : {"area_size", "num_obstacles"}) {
    if (c.config.contains(key)) c.labels[key] = c.config[key];
  }
  torch::manual_seed(0);
  c.actions = torch::rand({b, c.env->spec().num_agents, c.env->spec().action_dim}) * 2 - 1;
  return c;
}

// Every case of the grid at once, in --threads, --agents, --batch order.
std::vector<EnvCase> make_cases(const EnvBenchOptions& o, Registries& registries) {
  const auto& entry = registries.envs.get(o.env);
  std::vector<EnvCase> cases;
  for (int threads : o.threads) {
    for (int n : o.agents) {
      for (int b : o.batch) cases.push_back(make_case(o, entry, threads, n, b));
    }
  }
  return cases;
}

// us_per_substep_per_env for an env with a `substeps` key (the Bullet envs).
void add_substep_figure(const EnvCase& c, double step_s, nlohmann::json& row) {
  if (!c.config.contains("substeps")) return;
  const int substeps = c.config["substeps"].get<int>();
  row["substeps"] = substeps;
  row["us_per_substep_per_env"] = step_s * 1e6 / (static_cast<double>(c.batch) * substeps);
}

// The per-step figures of a case that took `step_s` seconds per env step of the batch.
void add_step_figures(const EnvCase& c, double step_s, nlohmann::json& row) {
  const double b = c.batch, n = c.labels.at("N").get<int>();
  row["real_time_s"] = step_s;
  row["env_steps_per_s"] = b / step_s;
  row["agent_steps_per_s"] = b * n / step_s;
  add_substep_figure(c, step_s, row);
}

// --rounds: every case's episodes in turn, R times; medians over the rounds.
nlohmann::json run_env_rounds(const EnvBenchOptions& o, Registries& registries) {
  torch::set_num_threads(1);
  std::vector<EnvCase> cases = make_cases(o, registries);
  std::vector<std::vector<double>> step_s(cases.size());  // [case][round] seconds per step
  for (EnvCase& c : cases) {
    if (c.env) c.time_episodes(1);  // warm-up, not counted: first touches of the worlds' memory
  }
  for (int r = 0; r < o.rounds; ++r) {
    for (size_t i = 0; i < cases.size(); ++i) {
      EnvCase& c = cases[i];
      if (!c.env) continue;
      const double steps = static_cast<double>(o.episodes) * c.env->spec().max_steps;
      step_s[i].push_back(c.time_episodes(o.episodes) / steps);
    }
    std::cerr << "bench env: round " << r + 1 << " of " << o.rounds << " done\n";
  }
  nlohmann::json rows = nlohmann::json::array();
  for (size_t i = 0; i < cases.size(); ++i) {
    const EnvCase& c = cases[i];
    nlohmann::json row = c.labels;
    if (!c.env) {
      rows.push_back(row);
      continue;
    }
    row["episodes"] = o.episodes;
    row["rounds"] = o.rounds;
    add_step_figures(c, median(step_s[i]), row);
    std::vector<double> per_round;
    for (double s : step_s[i]) per_round.push_back(c.batch / s);
    row["env_steps_per_s_rounds"] = per_round;
    // The speed-up over the grid's first thread count, same B and N, round by round.
    const int threads = c.labels.at("threads").get<int>();
    for (size_t j = 0; j < cases.size(); ++j) {
      const EnvCase& base = cases[j];
      if (!base.env || base.labels.at("threads").get<int>() != o.threads.front() ||
          threads == o.threads.front() || base.labels.at("B") != c.labels.at("B") ||
          base.labels.at("N") != c.labels.at("N")) {
        continue;
      }
      std::vector<double> speedup;
      for (int r = 0; r < o.rounds; ++r) speedup.push_back(step_s[j][r] / step_s[i][r]);
      row["speedup_over_threads"] = o.threads.front();
      row["speedup_rounds"] = speedup;
      row["speedup_median"] = median(speedup);
    }
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json run_env_bench(const EnvBenchOptions& o, Registries& registries) {
  const auto& entry = registries.envs.get(o.env);
  nlohmann::json rows = nlohmann::json::array();
  torch::set_num_threads(1);
  for (int threads : o.threads) {
    for (int n : o.agents) {
      for (int b : o.batch) {
        EnvCase c = make_case(o, entry, threads, n, b);  // one env alive at a time
        if (!c.env) {
          rows.push_back(c.labels);
          continue;
        }
        c.reset_all();
        const int64_t episode_steps = c.env->spec().max_steps;
        bench::BenchOptions bench_options{o.min_time_s};
        if (o.episodes > 0) {
          bench_options.iterations = static_cast<int64_t>(o.episodes) * episode_steps;
          c.labels["episodes"] = o.episodes;
        }
        std::vector<bench::BenchCase> cases = {
            {"env/" + o.env + "/B=" + std::to_string(b) + "/N=" + std::to_string(n) +
                 "/threads=" + std::to_string(threads),
             [&](benchmark::State& state) {
               int64_t step = 0;
               for (auto _ : state) {
                 if (o.episodes > 0 && step > 0 && step % episode_steps == 0) {
                   state.PauseTiming();
                   c.reset_all();
                   state.ResumeTiming();
                 }
                 auto result = c.env->step(c.actions);
                 benchmark::DoNotOptimize(result.reward.data_ptr());
                 ++step;
               }
               state.counters["env_steps_per_s"] =
                   benchmark::Counter(b, benchmark::Counter::kIsIterationInvariantRate);
               state.counters["agent_steps_per_s"] = benchmark::Counter(
                   static_cast<double>(b) * n, benchmark::Counter::kIsIterationInvariantRate);
             },
             c.labels}};
        nlohmann::json row = bench::run_bench_cases(cases, bench_options).at(0);
        add_substep_figure(c, row["real_time_s"].get<double>(), row);
        // The ray casts alone: every agent's LiDAR recast from the current states.
        if (auto* lidar = dynamic_cast<envs::lidar::LidarVecEnv*>(c.env.get())) {
          const double ray_s = seconds_per_call([&] { lidar->recast_lidar(); }, o.min_time_s);
          row["ray_cast_s"] = ray_s;
          row["ray_cast_fraction"] = ray_s / row["real_time_s"].get<double>();
        }
        rows.push_back(row);
      }
    }
  }
  return rows;
}
}  // namespace

Command add_bench_env(CLI::App& bench) {
  auto options = std::make_shared<EnvBenchOptions>();
  CLI::App* app = bench.add_subcommand("env", "Env steps/s and agent steps/s over B x N x threads");
  app->add_option("--env", options->env, "Env id")->capture_default_str();
  app->add_option("--batch", options->batch, "Batch sizes B (envs per VecEnv)")
      ->delimiter(',')
      ->check(CLI::Range(1, 1 << 20));
  app->add_option("--agents", options->agents, "Agent counts N")
      ->delimiter(',')
      ->check(CLI::Range(1, 1 << 20));
  app->add_option("--threads", options->threads, "Stepping thread counts")
      ->delimiter(',')
      ->check(CLI::Range(1, 1024));
  app->add_option("--min-time", options->min_time_s, "Seconds per case")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  CLI::Option* episodes =
      app->add_option("--episodes", options->episodes,
                      "Step exactly K whole episodes per case, each from a reset (0: --min-time)")
          ->check(CLI::Range(0, 1000000))
          ->capture_default_str();
  app->add_option("--rounds", options->rounds,
                  "Alternate the cases: R rounds of every case's --episodes in turn, medians "
                  "(0: each case once, through Google Benchmark)")
      ->check(CLI::Range(0, 10000))
      ->capture_default_str()
      ->needs(episodes);
  app->add_option("--max-agents", options->max_agents, "Skip cases with B x N above this")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 40))
      ->capture_default_str();
  return {app, [options](Registries& registries) {
            if (options->rounds > 0 && options->episodes == 0) {
              std::cerr << "smarl bench env: --rounds needs --episodes K with K >= 1\n";
              return 2;
            }
            const nlohmann::json rows = options->rounds > 0 ? run_env_rounds(*options, registries)
                                                            : run_env_bench(*options, registries);
            std::cout << nlohmann::json{{"benchmark", "env"}, {"results", rows}}.dump(2) << "\n";
            return 0;
          }};
}

}  // namespace smarl::cli
