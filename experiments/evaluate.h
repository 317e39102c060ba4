// Evaluation of a policy on fixed episodes (spec/algos.md §4.2, §4.5): E envs reset from fixed
// seeds, one deterministic (or sampled) episode each, safety and task metrics, optional frames.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "algos/algorithm.h"
#include "envs/vec_env.h"
#include "experiments/episode_metrics.h"

namespace smarl::experiments {

struct EvalOptions {
  bool stochastic = false;      // sample actions instead of tanh(μ)
  uint64_t seed = 0;            // root of the fixed episode seeds (and of sampled actions)
  int video_episodes = 0;       // render this many episodes (env 0..k-1) frame by frame
  // Also run the same episodes with every action 0 (the agents stay where they start: every env
  // starts at rest), for EvalResult::normalized_cost.
  bool idle_baseline = false;
};

struct EvalResult {
  EpisodeMetrics metrics;
  std::vector<double> episode_rewards;           // Σ_t r_t per episode
  std::vector<double> episode_max_h;             // max_{t,i,c} h per episode
  std::vector<double> episode_safe_rates;        // fraction of agents never unsafe, per episode
  std::vector<double> episode_goal_rates;        // env goal_rate() after the last step, per episode
  std::vector<std::vector<envs::Frame>> videos;  // [video_episodes][T+1] frames
  // With idle_baseline: Σ_t r_t per episode of the same episodes under zero actions, and the
  // normalised task cost Σ_e(−Σ_t r_t) / Σ_e(−Σ_t r_t of the idle episode): 1 = no better than
  // standing still, 0 = no cost at all (docs/glossary.md). It divides out the number of agents and
  // the distances the task asks them to travel, so agent counts and arena sizes compare. NaN
  // without idle_baseline or when the idle episodes cost nothing.
  std::vector<double> episode_idle_rewards;
  double normalized_cost = std::numeric_limits<double>::quiet_NaN();
  // With idle_baseline: safe_rate of those idle episodes (what standing still scores; 1 where the
  // start states are safe and nothing moves on its own). NaN without idle_baseline.
  double idle_safe_rate = std::numeric_limits<double>::quiet_NaN();
};

// The seeds of the fixed evaluation episodes: the same at every evaluation of a run.
std::vector<uint64_t> eval_seeds(uint64_t root, int episodes);

// One episode per env of `env` (its num_envs() is the number of episodes). metrics.goal_rate is
// the mean of episode_goal_rates: env.goal_rate() read on the final state x_T. The env is left in
// the final state of the policy's episodes, or with idle_baseline of the idle episodes.
EvalResult evaluate_policy(algos::Algorithm& algorithm, envs::VecEnv& env,
                           const EvalOptions& options);

}  // namespace smarl::experiments
