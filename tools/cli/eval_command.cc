// smarl eval RUN [--checkpoint K] [--episodes E] [--agents N] [--obstacles M] [--stochastic]
//                [--video [--video-episodes V]] [--seed S]
// Evaluates a checkpoint of a run on fixed episodes, as the reference's test.py, and writes the
// figures as JSON under RUN/eval/ (and MP4s under RUN/videos/<K>/).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "core/atomic_file.h"
#include "envs/video.h"
#include "experiments/evaluate.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct EvalCommandOptions {
  std::string run;
  int64_t checkpoint = -1;
  int episodes = 32;
  int agents = 0;
  int obstacles = -1;
  bool stochastic = false;
  bool video = false;
  int video_episodes = 3;
  int64_t seed = 1234;
};

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), pattern, value);
  return buffer;
}
}  // namespace

Command add_eval_command(CLI::App& root) {
  auto o = std::make_shared<EvalCommandOptions>();
  CLI::App* app = root.add_subcommand("eval", "Evaluate a trained run on fixed episodes");
  app->add_option("run", o->run, "Run folder")->required();
  app->add_option("--checkpoint", o->checkpoint, "Checkpoint iteration (default: the latest)");
  app->add_option("--episodes", o->episodes, "Episodes (one env each)")->check(CLI::Range(1, 100000));
  app->add_option("--agents", o->agents, "Number of agents (default: as trained)")->check(CLI::Range(1, 100000));
  app->add_option("--obstacles", o->obstacles, "Number of obstacles (default: as trained)")->check(CLI::Range(0, 100000));
  app->add_flag("--stochastic", o->stochastic, "Sample actions instead of the deterministic mode");
  app->add_flag("--video", o->video, "Render MP4s of the first episodes");
  app->add_option("--video-episodes", o->video_episodes, "Episodes to render with --video")->check(CLI::Range(1, 1000));
  app->add_option("--seed", o->seed, "Root seed of the episodes")->check(CLI::Range(int64_t{0}, int64_t{1} << 62));
  return {app, [o](Registries& registries) {
            auto spec = experiments::load_run_spec(o->run, registries);
            const auto last = experiments::latest_checkpoint(o->run);
            if (!last) throw core::CheckpointError(o->run + ": the run has no checkpoint");
            const int64_t k = o->checkpoint >= 0 ? o->checkpoint : *last;
            const std::string ckpt = experiments::checkpoint_dir(o->run, k);
            if (!std::filesystem::is_directory(ckpt)) {
              throw core::CheckpointError(o->run + ": no checkpoint " + std::to_string(k) +
                                          " (latest: " + std::to_string(*last) + ")");
            }
            core::Json env_config = spec.env_config;
            if (o->agents > 0) env_config["num_agents"] = o->agents;
            if (o->obstacles >= 0) env_config["num_obstacles"] = o->obstacles;
            const auto& env_entry = registries.envs.get(spec.env_id);
            env_entry.validate(env_config, "env");
            const int threads = experiments::resolve_threads(spec.train.num_threads);
            auto env = env_entry.make(env_config, envs::EnvBuildOptions{o->episodes, threads});
            algos::AlgoContext context{env->spec(), spec.train.iterations,
                                       static_cast<uint64_t>(spec.train.seed), torch::kCPU};
            auto algorithm = registries.algos.get(spec.algo_id).make(spec.algo_config, context);
            algorithm->load(ckpt);
            torch::set_num_threads(1);
            experiments::EvalOptions eval_options{o->stochastic, static_cast<uint64_t>(o->seed),
                                                  o->video ? o->video_episodes : 0};
            const auto result = experiments::evaluate_policy(*algorithm, *env, eval_options);
            const auto& m = result.metrics;
            const int n = env->spec().num_agents;
            std::printf("%s, checkpoint %lld, %d agents, %d episodes%s\n", spec.env_id.c_str(),
                        static_cast<long long>(k), n, o->episodes, o->stochastic ? ", stochastic" : "");
            std::printf("reward: %.4f, min/max reward: %.4f/%.4f\n", m.reward, m.reward_min, m.reward_max);
            std::printf("cost: %.4f, min/max cost: %.4f/%.4f\n", m.max_cost, m.max_cost_min, m.max_cost_max);
            std::printf("safe rate: %.2f%% +- %.2f%%\n", 100 * m.safe_rate, 100 * m.safe_rate_std);
            core::MetricsRow row;
            m.add_to(row, "");
            core::Json doc = {{"run", o->run}, {"checkpoint", k}, {"env", env_config},
                              {"episodes", o->episodes}, {"stochastic", o->stochastic},
                              {"seed", o->seed}, {"metrics", row.to_json()},
                              {"episode_rewards", result.episode_rewards},
                              {"episode_max_costs", result.episode_max_costs},
                              {"episode_safe_rates", result.episode_safe_rates}};
            const std::string name = "ckpt" + std::to_string(k) + "_n" + std::to_string(n) +
                                     "_ep" + std::to_string(o->episodes) +
                                     (o->obstacles >= 0 ? "_obs" + std::to_string(o->obstacles) : "") +
                                     (o->stochastic ? "_stochastic" : "") + ".json";
            const std::string out = o->run + "/eval/" + name;
            core::write_file_atomic(out, doc.dump(2) + "\n");
            std::cout << "wrote " << out << "\n";
            for (size_t v = 0; v < result.videos.size(); ++v) {
              const std::string video = o->run + "/videos/" + std::to_string(k) + "/n" +
                                        std::to_string(n) + "_epi" + (v < 10 ? "0" : "") +
                                        std::to_string(v) + "_reward" +
                                        format("%.3f", result.episode_rewards[v]) + "_cost" +
                                        format("%.3f", result.episode_max_costs[v]) + "_sr" +
                                        format("%.0f", 100 * result.episode_safe_rates[v]) + ".mp4";
              std::filesystem::create_directories(std::filesystem::path(video).parent_path());
              envs::write_mp4(result.videos[v], video);
              std::cout << "wrote " << video << "\n";
            }
            return 0;
          }};
}

}  // namespace smarl::cli
