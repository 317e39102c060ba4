// smarl eval RUN [--checkpoint K | --averaged] [--episodes E] [--agents N]... [--keep-density]
// [--obstacles M]
//                [--set env.key=value]... [--stochastic] [--video [--video-episodes V]] [--seed S]
// Evaluates a checkpoint of a run on fixed episodes, as the reference's test.py, once per agent
// count, and writes the figures as JSON under RUN/eval/ (and MP4s under RUN/videos/<K>/)
// (experiments/evaluate_run.h).
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "core/errors.h"
#include "experiments/evaluate_run.h"
#include "experiments/trainer.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct EvalCommandOptions {
  std::string run;
  experiments::EvalRunOptions eval;
  std::vector<int> agents;
  std::vector<std::string> overrides;
  bool video = false;
  int video_episodes = 3;
  int64_t seed = static_cast<int64_t>(experiments::EvalRunOptions{}.seed);
};

void print_result(const std::string& env_id, const experiments::EvalRunResult& r, int episodes,
                  bool stochastic) {
  const auto& m = r.eval.metrics;
  std::string checkpoint = "checkpoint " + std::to_string(r.checkpoint);
  if (!r.averaged_checkpoints.empty()) {
    checkpoint = "the actor averaged over checkpoints " +
                 std::to_string(r.averaged_checkpoints.front()) + "-" +
                 std::to_string(r.averaged_checkpoints.back()) + " (" +
                 std::to_string(r.averaged_checkpoints.size()) + ")";
  }
  std::printf("%s, %s, %d agents, %d episodes%s\n", env_id.c_str(), checkpoint.c_str(),
              r.num_agents, episodes, stochastic ? ", stochastic" : "");
  std::printf("reward: %.4f, min/max reward: %.4f/%.4f\n", m.reward, m.reward_min, m.reward_max);
  std::printf("max_h: %.4f, min/max max_h: %.4f/%.4f\n", m.max_h, m.max_h_min, m.max_h_max);
  std::printf("violation: %.4f\n", m.violation);
  if (std::isfinite(r.eval.normalized_cost)) {
    std::printf("normalized cost: %.4f (task cost / the same episodes' with every action 0)\n",
                r.eval.normalized_cost);
  } else {
    std::printf("normalized cost: n/a (the episodes cost nothing with every action 0)\n");
  }
  std::printf("safe rate: %.2f%% +- %.2f%% (standing still: %.2f%%)\n", 100 * m.safe_rate,
              100 * m.safe_rate_std, 100 * r.eval.idle_safe_rate);
  if (!m.cost_names.empty()) {
    std::printf("unsafe agents by constraint:");
    for (size_t c = 0; c < m.cost_names.size(); ++c) {
      std::printf("%s %s %.2f%%", c ? "," : "", m.cost_names[c].c_str(),
                  100 * m.unsafe_frac_by_cost[c]);
    }
    std::printf("\n");
  }
  if (m.goal_rate) std::printf("goal rate: %.2f%%\n", 100 * *m.goal_rate);
  if (m.goal_rate_agent_radius) {
    std::printf("goal rate, agent radius: %.2f%%\n", 100 * *m.goal_rate_agent_radius);
  }
  std::printf("wrote %s\n", r.json_path.c_str());
  for (const auto& video : r.video_paths) std::printf("wrote %s\n", video.c_str());
}

}  // namespace

std::vector<std::string> env_overrides_of(const std::vector<std::string>& assignments,
                                          const std::string& command) {
  std::vector<std::string> overrides;
  for (const auto& assignment : assignments) {
    if (assignment.rfind("env.", 0) != 0) {
      throw core::ConfigError(
          "--set", assignment + ": " + command + " changes only the env (env.key=value)");
    }
    overrides.push_back(assignment.substr(4));
  }
  return overrides;
}

Command add_eval_command(CLI::App& root) {
  auto o = std::make_shared<EvalCommandOptions>();
  CLI::App* app = root.add_subcommand("eval", "Evaluate a trained run on fixed episodes");
  app->add_option("run", o->run, "Run folder")->required();
  CLI::Option* checkpoint = app->add_option("--checkpoint", o->eval.checkpoint,
                                            "Checkpoint iteration (default: the latest)")
                                ->check(CLI::Range(int64_t{0}, int64_t{1} << 62));
  app->add_flag("--averaged", o->eval.averaged,
                "Evaluate RUN/averaged, the actor averaged over checkpoints by `smarl average`")
      ->excludes(checkpoint);
  app->add_option("--episodes", o->eval.episodes, "Episodes (one env each)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--agents", o->agents,
                  "Number of agents (default: as trained); repeat it to evaluate several counts")
      ->check(CLI::Range(1, 100000));
  app->add_flag("--keep-density", o->eval.keep_density,
                "With --agents: scale area_size by sqrt(N / trained N) and num_obstacles by "
                "N / trained N");
  app->add_option("--obstacles", o->eval.obstacles, "Number of obstacles (default: as trained)")
      ->check(CLI::Range(0, 100000));
  app->add_option("--set", o->overrides, "Override an env value: env.key=value (repeatable)");
  app->add_flag("--stochastic", o->eval.stochastic,
                "Sample actions instead of the deterministic mode");
  app->add_flag("--video", o->video, "Render MP4s of the first episodes");
  app->add_option("--video-episodes", o->video_episodes, "Episodes to render with --video")
      ->check(CLI::Range(1, 1000));
  app->add_option("--seed", o->seed, "Root seed of the episodes")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 62));
  return {app, [o](Registries& registries) {
            experiments::EvalRunOptions options = o->eval;
            options.video_episodes = o->video ? o->video_episodes : 0;
            options.seed = static_cast<uint64_t>(o->seed);
            options.env_overrides = env_overrides_of(o->overrides, "eval");
            const std::string env_id = experiments::load_run_spec(o->run, registries).env_id;
            std::vector<int> counts = o->agents.empty() ? std::vector<int>{0} : o->agents;
            std::vector<experiments::EvalRunResult> results;
            for (const int n : counts) {
              options.agents = n;
              results.push_back(experiments::evaluate_run(o->run, options, registries));
              print_result(env_id, results.back(), options.episodes, options.stochastic);
              std::fflush(stdout);
            }
            if (results.size() > 1) {
              std::printf("\n%8s %10s %10s %10s %10s %10s %10s %10s %12s\n", "agents", "area_size",
                          "obstacles", "reward", "norm_cost", "max_h", "safe_rate", "goal_rate",
                          "goal_r_agent");
              for (const auto& r : results) {
                const auto& m = r.eval.metrics;
                std::printf("%8d %10s %10s %10.4f %10.4f %10.4f %10.4f %10.4f %12.4f\n",
                            r.num_agents,
                            experiments::env_config_value(r.env_config, "area_size").c_str(),
                            experiments::env_config_value(r.env_config, "num_obstacles").c_str(),
                            m.reward, r.eval.normalized_cost, m.max_h, m.safe_rate,
                            m.goal_rate.value_or(std::nan("")),
                            m.goal_rate_agent_radius.value_or(std::nan("")));
              }
            }
            return 0;
          }};
}

}  // namespace smarl::cli
