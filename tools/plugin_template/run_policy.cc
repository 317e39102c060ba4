// Runs a trained LidarSpread policy (the quickstart's) in a loop over the LiDAR env through the
// deployment API: no trainer, no algorithm, no env registry. Prints the actions of the first
// steps and the policy's throughput in agent-actions per second.
//   run_policy RUN_FOLDER [STEPS] [SCENES]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <numeric>
#include <vector>

#include <torch/torch.h>

#include "core/config.h"
#include "envs/lidar/lidar_envs.h"
#include "experiments/deployed_policy.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: run_policy RUN_FOLDER [STEPS] [SCENES]\n";
    return 2;
  }
  const int steps = argc > 2 ? std::atoi(argv[2]) : 128;
  const int scenes = argc > 3 ? std::atoi(argv[3]) : 1;
  if (steps < 1 || scenes < 1) {
    std::cerr << "run_policy: STEPS and SCENES must be positive integers\n";
    return 2;
  }
  try {
    torch::set_num_threads(1);
    auto policy = smarl::experiments::DeployedPolicy::load(argv[1]);
    if (policy.env_id() != std::string("LidarSpread")) {
      std::cerr << "run_policy: this example drives LidarSpread; the run trained on "
                << policy.env_id().value_or("an unknown env") << "\n";
      return 2;
    }
    // The run's env, built from its config directly (the class, not the registry).
    const auto env_config =
        smarl::core::parse_config<smarl::envs::lidar::LidarConfig>(policy.env_config(), "env");
    smarl::envs::lidar::LidarSpread env(env_config, smarl::envs::EnvBuildOptions{scenes, 1});
    std::vector<uint64_t> seeds(scenes);
    std::iota(seeds.begin(), seeds.end(), 1);
    auto graph = env.reset(seeds);
    policy.reset();
    std::cout << "policy: " << policy.checkpoint_dir() << " (" << env.spec().num_agents
              << " agents, " << scenes << " scene(s))\n";
    double policy_seconds = 0.0, reward = 0.0;
    int64_t unsafe_agent_steps = 0;
    for (int t = 0; t < steps; ++t) {
      const auto start = std::chrono::steady_clock::now();
      const torch::Tensor actions = policy.act(graph);  // [B,N,2]
      policy_seconds +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (t < 3) {
        const auto a = actions[0];
        std::printf("step %d:", t);
        for (int64_t i = 0; i < a.size(0); ++i) {
          std::printf("  agent %lld (%+.3f, %+.3f)", static_cast<long long>(i),
                      a[i][0].item<float>(), a[i][1].item<float>());
        }
        std::printf("\n");
      }
      auto result = env.step(actions);
      reward += result.reward.sum().item<double>() / scenes;
      unsafe_agent_steps += (std::get<0>(result.cost.max(-1)) > 0).sum().item<int64_t>();
      graph = result.graph;
    }
    const double agent_actions = static_cast<double>(steps) * scenes * env.spec().num_agents;
    std::printf("%d steps: reward %.3f per scene, %lld unsafe agent-steps\n", steps, reward,
                static_cast<long long>(unsafe_agent_steps));
    std::printf("policy: %.0f agent-actions/s (%.1f us per agent-step, %.1f us per step)\n",
                agent_actions / policy_seconds, 1e6 * policy_seconds / agent_actions,
                1e6 * policy_seconds / steps);
  } catch (const std::exception& e) {
    std::cerr << "run_policy: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
