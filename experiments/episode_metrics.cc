#include "experiments/episode_metrics.h"

#include <algorithm>

#include "core/errors.h"

namespace smarl::experiments {

namespace {

// The unsafe (episode, agent) pairs as safe_rate has them (not h < 0, so a NaN cost counts too)
// and the first step at which each was unsafe. costs [E,T,N,H].
struct FirstUnsafe {
  torch::Tensor ever;   // [E·N] bool
  torch::Tensor first;  // [E·N] int64, the first unsafe t (0 where never unsafe)
};

FirstUnsafe first_unsafe(const torch::Tensor& costs) {
  const auto unsafe = costs.amax(3).lt(0.0).logical_not();  // [E,T,N]
  return {unsafe.any(1).flatten(),
          unsafe.to(torch::kUInt8).argmax(1).flatten().to(torch::kInt64)};  // first max: first true
}

// values [E,T,N] of each unsafe pair in the state of its first unsafe step: [unsafe pairs].
torch::Tensor at_first_unsafe(const torch::Tensor& values, const FirstUnsafe& onset) {
  const int64_t E = values.size(0), T = values.size(1), N = values.size(2);
  return values.permute({0, 2, 1})
      .reshape({E * N, T})
      .gather(1, onset.first.unsqueeze(1))
      .squeeze(1)
      .masked_select(onset.ever);
}

}  // namespace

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

  const FirstUnsafe onset = first_unsafe(costs);
  const auto first_of_unsafe = onset.first.masked_select(onset.ever);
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

void add_goal_distances(EpisodeMetrics& m, const torch::Tensor& costs,
                        const torch::Tensor& goal_distances) {
  SMARL_CHECK(
      costs.dim() == 4 && goal_distances.dim() == 3 && goal_distances.size(0) == costs.size(0) &&
          goal_distances.size(1) == costs.size(1) && goal_distances.size(2) == costs.size(2),
      "goal distances must be [E,T,N] matching costs " << costs.sizes() << ", got "
                                                       << goal_distances.sizes());
  const auto distances = goal_distances.to(torch::kFloat64);
  const auto at_onset = at_first_unsafe(distances, first_unsafe(costs));
  const auto all = distances.flatten();
  m.first_unsafe_goal_distance_counts.clear();
  m.goal_distance_step_shares.clear();
  for (size_t k = 0; k < kGoalDistanceEdges.size(); ++k) {
    const auto in_bin = [&](const torch::Tensor& d) {
      auto in = d.ge(kGoalDistanceEdges[k]);
      if (k + 1 < kGoalDistanceEdges.size()) in = in.logical_and(d.lt(kGoalDistanceEdges[k + 1]));
      return in;
    };
    m.first_unsafe_goal_distance_counts.push_back(in_bin(at_onset).sum().item<int64_t>());
    m.goal_distance_step_shares.push_back(in_bin(all).to(torch::kFloat64).mean().item<double>());
  }
}

void add_speeds(EpisodeMetrics& m, const torch::Tensor& costs, const torch::Tensor& speeds) {
  SMARL_CHECK(
      costs.dim() == 4 && speeds.dim() == 3 && speeds.size(0) == costs.size(0) &&
          speeds.size(1) == costs.size(1) && speeds.size(2) == costs.size(2),
      "speeds must be [E,T,N] matching costs " << costs.sizes() << ", got " << speeds.sizes());
  const auto values = speeds.to(torch::kFloat64);
  m.mean_speed = values.mean().item<double>();
  const auto at_onset = at_first_unsafe(values, first_unsafe(costs));
  m.first_unsafe_speed.reset();
  if (at_onset.numel() > 0) m.first_unsafe_speed = at_onset.mean().item<double>();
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
