#include "experiments/evaluate.h"

#include "core/errors.h"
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
  const int64_t T = env.spec().max_steps;  // collect.steps = 0: episodes of max_steps steps
  torch::Tensor goal_rates, covered_rates;  // [E] float64, of the final state x_T
  std::vector<torch::Tensor> goal_distances;  // [E,N] of x_0 ... x_{T-1}, where the env has them
  std::vector<torch::Tensor> speeds;          // [E,N] of x_0 ... x_{T-1}, where the env has them
  collect.observer = [&](const envs::VecEnv& e, int64_t t) {
    for (int v = 0; v < videos; ++v) result.videos[v].push_back(e.render_frame(v));
    if (t < T) {  // the pre-step states, whose costs the rollout stores (spec/algos.md §2.2)
      if (auto d = e.agent_goal_distance(); d.defined()) goal_distances.push_back(std::move(d));
      if (auto v = e.agent_speed(); v.defined()) speeds.push_back(std::move(v));
    }
    if (t == T) {  // after the last step
      goal_rates = e.goal_rate(envs::GoalRadius::kReward).to(torch::kFloat64);
      covered_rates = e.goal_rate(envs::GoalRadius::kAgent).to(torch::kFloat64);
    }
  };
  const auto policy = algorithm.eval_policy(
      options.stochastic, core::make_torch_generator(core::derive_seed(options.seed, "eval_actions")));
  auto rollout =
      algos::collect_rollout(env, eval_seeds(options.seed, episodes),
                             algorithm.initial_state(episodes, env.spec().num_agents), policy, collect);
  const auto rewards = rollout.rewards.transpose(0, 1);  // [E,T]
  const auto costs = rollout.costs.transpose(0, 1);      // [E,T,N,H]
  result.metrics = compute_episode_metrics(rewards, costs);
  SMARL_CHECK(env.spec().cost_names.size() == static_cast<size_t>(costs.size(3)),
              env.spec().id << " names " << env.spec().cost_names.size() << " costs but has "
                            << costs.size(3));
  result.metrics.cost_names = env.spec().cost_names;
  if (!goal_distances.empty()) {
    SMARL_CHECK(static_cast<int64_t>(goal_distances.size()) == T,
                env.spec().id << ": agent_goal_distance() defined at " << goal_distances.size()
                              << " of " << T << " steps");
    add_goal_distances(result.metrics, costs, torch::stack(goal_distances, 1));  // [E,T,N]
  }
  if (!speeds.empty()) {
    SMARL_CHECK(
        static_cast<int64_t>(speeds.size()) == T,
        env.spec().id << ": agent_speed() defined at " << speeds.size() << " of " << T << " steps");
    add_speeds(result.metrics, costs, torch::stack(speeds, 1));  // [E,T,N]
  }
  SMARL_CHECK(goal_rates.defined() && goal_rates.dim() == 1 && goal_rates.size(0) == episodes,
              env.spec().id << ": goal_rate() must be [" << episodes << "] at the final step");
  result.metrics.goal_rate = goal_rates.mean().item<double>();
  result.metrics.goal_rate_agent_radius = covered_rates.mean().item<double>();
  const auto returns = rewards.sum(1).to(torch::kFloat64);
  const auto max_h = costs.amax({1, 2, 3}).to(torch::kFloat64);
  const auto safe = costs.amax({1, 3}).lt(0.0).to(torch::kFloat64).mean(1);
  for (int e = 0; e < episodes; ++e) {
    result.episode_rewards.push_back(returns[e].item<double>());
    result.episode_max_h.push_back(max_h[e].item<double>());
    result.episode_safe_rates.push_back(safe[e].item<double>());
    result.episode_goal_rates.push_back(goal_rates[e].item<double>());
  }
  if (options.idle_baseline) {
    rollout = algos::Rollout{};  // its graphs (T·E·N·K rows) are not needed by the idle pass
    const auto idle = [&](const core::GraphBatch&, const torch::Tensor& state) {
      return algos::PolicyStep{torch::zeros({episodes, env.spec().num_agents, env.spec().action_dim}),
                               torch::Tensor(), state};
    };
    const auto still = algos::collect_rollout(env, eval_seeds(options.seed, episodes),
                                              algorithm.initial_state(episodes, env.spec().num_agents),
                                              idle, algos::CollectOptions{});
    const auto idle_returns = still.rewards.sum(0).to(torch::kFloat64);  // [E]
    for (int e = 0; e < episodes; ++e) result.episode_idle_rewards.push_back(idle_returns[e].item<double>());
    result.idle_safe_rate =
        compute_episode_metrics(still.rewards.transpose(0, 1), still.costs.transpose(0, 1))
            .safe_rate;
    const double idle_cost = -idle_returns.sum().item<double>();
    if (idle_cost > 0) result.normalized_cost = -returns.sum().item<double>() / idle_cost;
  }
  return result;
}

}  // namespace smarl::experiments
