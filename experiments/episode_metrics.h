// Safety and task metrics of evaluation episodes, computed exactly as the reference does
// (spec/envs.md §11, spec/algos.md §4.2 and §4.5).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/metrics.h"

namespace smarl::experiments {

struct EpisodeMetrics {
  // Trainer eval (spec/algos.md §4.2).
  double reward = 0.0;        // mean over episodes of Σ_t r_t
  double reward_min = 0.0;    // min / max over episodes of Σ_t r_t
  double reward_max = 0.0;
  double reward_final = 0.0;  // mean over episodes of r_{T-1}
  double violation = 0.0;     // mean over episodes of Σ_t max(max_i max_c h, 0)
  double unsafe_frac = 0.0;   // mean over (episode, agent) of [max_t max_c h >= 1e-6]
  // test.py (spec/algos.md §4.5).
  double max_h = 0.0;          // mean over episodes of max_{t,i,c} h (may be < 0: safe by a margin)
  double max_h_min = 0.0;      // min / max over episodes of that
  double max_h_max = 0.0;
  double safe_rate = 0.0;      // mean over (episode, agent) of [no t, c with h >= 0]
  double safe_rate_std = 0.0;  // population std of that indicator over (episode, agent)
  // Task completion: mean over episodes of the env's goal_rate() on the state after the last step
  // (envs/vec_env.h). Set by evaluate_policy; unset where only rewards and costs are known
  // (compute_episode_metrics, e.g. the trainer's rollout/ figures).
  std::optional<double> goal_rate;               // within dist2goal (GoalRadius::kReward)
  std::optional<double> goal_rate_agent_radius;  // within the agent radius (GoalRadius::kAgent)
  // Per cost component c (the env's cost_names): mean over (episode, agent) of
  // [max_t h_c >= 1e-6], i.e. unsafe_frac of that constraint alone, which says which constraint
  // the unsafe agents broke. Named only where the names are known (cost_names, set by
  // evaluate_policy).
  std::vector<double> unsafe_frac_by_cost;  // [H]
  std::vector<std::string> cost_names;      // [H] or empty
  // When the unsafe agents first broke a constraint: the (episode, agent) pairs with some h >= 0
  // (those safe_rate counts as unsafe) by the first such step t (0: the start state; costs are
  // those of the pre-step states x_0 ... x_{T-1}, as the reference's), counted in the bins
  // [edges[k], edges[k+1]) of first_unsafe_step_edges: 0, 1, 2, 4, 8, ... (powers of two), T.
  // Violations at the first steps come from the start states; late ones from the policy.
  std::vector<int64_t> first_unsafe_step_edges;   // [bins + 1]
  std::vector<int64_t> first_unsafe_step_counts;  // [bins], sums to the unsafe pairs
  // Where they were then, for envs that assign each agent a goal (VecEnv::agent_goal_distance):
  // the unsafe pairs by their distance to their own goal in the state of their first unsafe step,
  // counted in the bins [edges[k], edges[k+1]) of kGoalDistanceEdges, the last bin open; beside it
  // the share of all (episode, step, agent) triples in each bin, which says how often an agent is
  // there at all. Empty for other envs (set by add_goal_distances).
  std::vector<int64_t> first_unsafe_goal_distance_counts;  // [bins], sums to the unsafe pairs
  std::vector<double> goal_distance_step_shares;           // [bins], sums to 1
  // How fast the agents moved, for envs with planar agent velocities (VecEnv::agent_speed): the
  // mean speed over all (episode, step, agent) triples, and over the unsafe pairs in the state of
  // their first unsafe step (unset when no agent was unsafe). Unset for other envs (set by
  // add_speeds).
  std::optional<double> mean_speed;
  std::optional<double> first_unsafe_speed;
  int64_t episodes = 0;

  // "eval/reward", "eval/violation", "eval/max_h", "eval/safe_rate", ... (prefix + name; the
  // names are defined in docs/glossary.md); "goal_rate", "goal_rate_agent_radius" only when set;
  // "unsafe_frac_<cost name>" (spaces as underscores, e.g. unsafe_frac_agent_collisions) when
  // cost_names is.
  void add_to(core::MetricsRow& row, const std::string& prefix) const;
};

// Lower edges of the goal-distance bins: the agent radius of the LiDAR and MPE envs (0.05), its
// diameter, then 0.2, 0.5, 1 (the last bin [1, inf)).
inline const std::vector<double> kGoalDistanceEdges = {0.0, 0.05, 0.1, 0.2, 0.5, 1.0};

// "unsafe_frac_" + the cost name with spaces as underscores.
std::string unsafe_frac_key(const std::string& cost_name);

// rewards [E,T], costs [E,T,N,H] (E episodes, time-major or not: only the axes' meaning matters,
// so pass time as dim 1). Leaves goal_rate unset.
EpisodeMetrics compute_episode_metrics(const torch::Tensor& rewards, const torch::Tensor& costs);

// Fills m's goal-distance counts from costs [E,T,N,H] and goal_distances [E,T,N], the distance of
// each agent to its goal in the state whose cost is costs[:, t] (the same axes as costs).
void add_goal_distances(EpisodeMetrics& m, const torch::Tensor& costs,
                        const torch::Tensor& goal_distances);

// Fills m's mean_speed and first_unsafe_speed from costs [E,T,N,H] and speeds [E,T,N], each
// agent's speed in the state whose cost is costs[:, t].
void add_speeds(EpisodeMetrics& m, const torch::Tensor& costs, const torch::Tensor& speeds);

}  // namespace smarl::experiments
