#include "experiments/episode_metrics.h"

#include <algorithm>

#include "core/errors.h"

namespace smarl::experiments {

EpisodeMetrics compute_episode_metrics(const torch::Tensor& rewards_in,
                                       const torch::Tensor& costs_in) {
  SMARL_CHECK(rewards_in.dim() == 2, "rewards must be [E,T], got " << rewards_in.sizes());
  SMARL_CHECK(costs_in.dim() == 4 && costs_in.size(0) == rewards_in.size(0) &&
                  costs_in.size(1) == rewards_in.size(1),
              "costs must be [E,T,N,H] matching rewards " << rewards_in.sizes() << ", got "
                                                          << costs_in.sizes());
  const auto rewards = rewards_in.to(torch::kFloat64);
  const auto costs = costs_in.to(torch::kFloat64);
  const int64_t T = rewards.size(1);
  EpisodeMetrics m;
  m.episodes = rewards.size(0);
  const auto returns = rewards.sum(1);  // [E]
  m.reward = returns.mean().item<double>();
  m.reward_min = returns.min().item<double>();
  m.reward_max = returns.max().item<double>();
  m.reward_final = rewards.select(1, T - 1).mean().item<double>();
  const auto step_cost = costs.clamp_min(0).amax({2, 3});  // [E,T]
  m.violation = step_cost.sum(1).mean().item<double>();
  const auto agent_max = costs.amax({1, 3});  // [E,N] max over t and c
  m.unsafe_frac = agent_max.ge(1e-6).to(torch::kFloat64).mean().item<double>();
  const auto component_unsafe =
      costs.amax(1).ge(1e-6).to(torch::kFloat64).mean(torch::IntArrayRef{0, 1});  // [H]
  for (int64_t c = 0; c < costs.size(3); ++c) {
    m.unsafe_frac_by_cost.push_back(component_unsafe[c].item<double>());
  }
  const auto episode_max = costs.amax({1, 2, 3});  // [E]
  m.max_h = episode_max.mean().item<double>();
  m.max_h_min = episode_max.min().item<double>();
  m.max_h_max = episode_max.max().item<double>();
  const auto safe = agent_max.lt(0.0).to(torch::kFloat64);  // [E,N]
  m.safe_rate = safe.mean().item<double>();
  m.safe_rate_std = safe.std(/*unbiased=*/false).item<double>();

  // Unsafe as safe_rate has it (not h < 0, so a NaN cost counts too).
  const auto unsafe = costs.amax(3).lt(0.0).logical_not();          // [E,T,N]
  const auto ever_unsafe = unsafe.any(1).flatten();                 // [E·N]
  const auto first = unsafe.to(torch::kUInt8).argmax(1).flatten();  // [E·N] first max: first true
  const auto first_of_unsafe = first.masked_select(ever_unsafe).to(torch::kInt64);
  for (int64_t edge = 0; edge < T; edge = edge == 0 ? 1 : 2 * edge) {
    m.first_unsafe_step_edges.push_back(edge);
  }
  m.first_unsafe_step_edges.push_back(T);
  for (size_t k = 0; k + 1 < m.first_unsafe_step_edges.size(); ++k) {
    const auto in_bin = first_of_unsafe.ge(m.first_unsafe_step_edges[k])
                            .logical_and(first_of_unsafe.lt(m.first_unsafe_step_edges[k + 1]));
    m.first_unsafe_step_counts.push_back(in_bin.sum().item<int64_t>());
  }
  return m;
}

void EpisodeMetrics::add_to(core::MetricsRow& row, const std::string& prefix) const {
  row.set(prefix + "reward", reward)
      .set(prefix + "reward_min", reward_min)
      .set(prefix + "reward_max", reward_max)
      .set(prefix + "reward_final", reward_final)
      .set(prefix + "violation", violation)
      .set(prefix + "unsafe_frac", unsafe_frac)
      .set(prefix + "max_h", max_h)
      .set(prefix + "max_h_min", max_h_min)
      .set(prefix + "max_h_max", max_h_max)
      .set(prefix + "safe_rate", safe_rate)
      .set(prefix + "safe_rate_std", safe_rate_std);
  if (goal_rate) row.set(prefix + "goal_rate", *goal_rate);
  if (goal_rate_agent_radius) row.set(prefix + "goal_rate_agent_radius", *goal_rate_agent_radius);
  if (cost_names.empty()) return;
  SMARL_CHECK(
      cost_names.size() == unsafe_frac_by_cost.size(),
      cost_names.size() << " cost names for " << unsafe_frac_by_cost.size() << " cost components");
  for (size_t c = 0; c < cost_names.size(); ++c) {
    row.set(prefix + unsafe_frac_key(cost_names[c]), unsafe_frac_by_cost[c]);
  }
}

std::string unsafe_frac_key(const std::string& cost_name) {
  std::string key = "unsafe_frac_" + cost_name;
  std::replace(key.begin(), key.end(), ' ', '_');
  return key;
}

}  // namespace smarl::experiments
