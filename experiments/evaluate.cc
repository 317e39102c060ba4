#include "experiments/evaluate.h"

#include "core/rng.h"

namespace smarl::experiments {

std::vector<uint64_t> eval_seeds(uint64_t root, int episodes) {
  std::vector<uint64_t> seeds(episodes);
  for (int i = 0; i < episodes; ++i) seeds[i] = core::derive_seed(root, "eval", i);
  return seeds;
}

EvalResult evaluate_policy(algos::Algorithm& algorithm, envs::VecEnv& env,
                           const EvalOptions& options) {
  EvalResult result;
  const int episodes = env.num_envs();
  const int videos = std::min(options.video_episodes, episodes);
  result.videos.resize(videos);
  algos::CollectOptions collect;
  collect.stored_state = algos::StoredState::kPostStep;
  if (videos > 0) {
    collect.observer = [&](const envs::VecEnv& e, int64_t) {
      for (int v = 0; v < videos; ++v) result.videos[v].push_back(e.render_frame(v));
    };
  }
  const auto policy = algorithm.eval_policy(
      options.stochastic, core::make_torch_generator(core::derive_seed(options.seed, "eval_actions")));
  const auto rollout =
      algos::collect_rollout(env, eval_seeds(options.seed, episodes),
                             algorithm.initial_state(episodes, env.spec().num_agents), policy, collect);
  const auto rewards = rollout.rewards.transpose(0, 1);  // [E,T]
  const auto costs = rollout.costs.transpose(0, 1);      // [E,T,N,H]
  result.metrics = compute_episode_metrics(rewards, costs);
  const auto returns = rewards.sum(1).to(torch::kFloat64);
  const auto max_h = costs.amax({1, 2, 3}).to(torch::kFloat64);
  const auto safe = costs.amax({1, 3}).lt(0.0).to(torch::kFloat64).mean(1);
  for (int e = 0; e < episodes; ++e) {
    result.episode_rewards.push_back(returns[e].item<double>());
    result.episode_max_h.push_back(max_h[e].item<double>());
    result.episode_safe_rates.push_back(safe[e].item<double>());
  }
  return result;
}

}  // namespace smarl::experiments
