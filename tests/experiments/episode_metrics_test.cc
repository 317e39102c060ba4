// The episode metrics on hand-built rewards and costs, and evaluate_policy's goal rate on the final
// state of a scripted CountingEnv episode.
#include "experiments/episode_metrics.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "experiments/evaluate.h"
#include "tests/testing/counting_env.h"

namespace smarl::experiments {
namespace {

// First unsafe steps, T = 5: bins [0,1) [1,2) [2,4) [4,5). Episode 0: agent 0 unsafe at t = 2
// and again at 4 (counted once, at 2), agent 1 never (h just below 0). Episode 1: agent 0 from
// t = 0, agent 1 at h = 0.0 exactly at t = 1 (unsafe, as for safe_rate).
TEST(EpisodeMetrics, FirstUnsafeStepsByPowerOfTwoBins) {
  auto costs = torch::full({2, 5, 2, 1}, -1e-7, torch::kFloat64);
  costs[0][2][0][0] = 0.3;
  costs[0][4][0][0] = 0.1;
  costs[1][0][0][0] = 0.2;
  costs[1][1][1][0] = 0.0;
  const auto m = compute_episode_metrics(torch::zeros({2, 5}), costs);
  EXPECT_EQ(m.first_unsafe_step_edges, (std::vector<int64_t>{0, 1, 2, 4, 5}));
  EXPECT_EQ(m.first_unsafe_step_counts, (std::vector<int64_t>{1, 1, 1, 0}));
  EXPECT_DOUBLE_EQ(m.safe_rate, 0.25);  // the one pair no bin counts
  // The last, shorter bin [4, 5): episode 0's agent 1 unsafe at the last step only; a NaN cost
  // (unsafe for safe_rate) at t = 3 of episode 1's agent 1 changes nothing there (first at 1).
  costs[0][4][1][0] = 1.0;
  costs[1][3][1][0] = std::nan("");
  const auto more = compute_episode_metrics(torch::zeros({2, 5}), costs);
  EXPECT_EQ(more.first_unsafe_step_counts, (std::vector<int64_t>{1, 1, 1, 1}));
  EXPECT_DOUBLE_EQ(more.safe_rate, 0.0);
  // A NaN is counted where it comes first.
  auto nan_first = torch::full({1, 2, 1, 1}, -1.0, torch::kFloat64);
  nan_first[0][1][0][0] = std::nan("");
  EXPECT_EQ(compute_episode_metrics(torch::zeros({1, 2}), nan_first).first_unsafe_step_counts,
            (std::vector<int64_t>{0, 1}));
  // T = 128: edges 0, 1, 2, 4, ..., 64, 128; every pair unsafe at its last step only.
  const auto late = compute_episode_metrics(
      torch::zeros({1, 128}),
      torch::cat({torch::full({1, 127, 3, 1}, -1.0), torch::ones({1, 1, 3, 1})}, 1));
  EXPECT_EQ(late.first_unsafe_step_edges, (std::vector<int64_t>{0, 1, 2, 4, 8, 16, 32, 64, 128}));
  EXPECT_EQ(late.first_unsafe_step_counts, (std::vector<int64_t>{0, 0, 0, 0, 0, 0, 0, 3}));
}

// Goal distances at the first unsafe step, T = 3, 3 agents: agent 0 first unsafe at t = 1 at
// distance 0.07 (bin [0.05, 0.1)), agent 1 at t = 0 at 0.0 (bin [0, 0.05)), agent 2 at t = 2 at
// 3.0 (the open bin [1, inf)); agent 2's earlier distances (0.2, 0.6) are not where it broke.
// costs [1,3,3,2] (T = 3, 3 agents, 2 constraints) of the first-unsafe-step tests: agent 0 first
// unsafe at t = 1, agent 1 at t = 0, agent 2 at t = 2.
torch::Tensor first_unsafe_pattern() {
  auto costs = torch::full({1, 3, 3, 2}, -0.5, torch::kFloat64);
  costs[0][1][0][1] = 0.5;  // obstacle
  costs[0][2][0][0] = 0.5;  // later again: counted at t = 1
  costs[0][0][1][0] = 0.0;  // h = 0 counts as unsafe
  costs[0][2][2][1] = 0.7;
  return costs;
}

TEST(EpisodeMetrics, GoalDistanceAtTheFirstUnsafeStep) {
  const auto costs = first_unsafe_pattern();
  const auto distances = torch::tensor(
                             {// t = 0: agents 0, 1, 2
                              0.30, 0.00, 0.20,
                              // t = 1
                              0.07, 0.04, 0.60,
                              // t = 2
                              0.01, 0.12, 3.00},
                             torch::kFloat32)
                             .reshape({1, 3, 3});
  auto m = compute_episode_metrics(torch::zeros({1, 3}), costs);
  EXPECT_TRUE(m.first_unsafe_goal_distance_counts.empty());  // no distances given
  add_goal_distances(m, costs, distances);
  EXPECT_EQ(m.first_unsafe_goal_distance_counts, (std::vector<int64_t>{1, 1, 0, 0, 0, 1}));
  // The 9 (step, agent) distances: [0, 0.05): 0.00, 0.04, 0.01; [0.05, 0.1): 0.07; [0.1, 0.2):
  // 0.12; [0.2, 0.5): 0.30, 0.20; [0.5, 1): 0.60; [1, inf): 3.00.
  const std::vector<double> shares = {3 / 9.0, 1 / 9.0, 1 / 9.0, 2 / 9.0, 1 / 9.0, 1 / 9.0};
  ASSERT_EQ(m.goal_distance_step_shares.size(), shares.size());
  for (size_t k = 0; k < shares.size(); ++k) {
    EXPECT_DOUBLE_EQ(m.goal_distance_step_shares[k], shares[k]) << "bin " << k;
  }
  EXPECT_THROW(add_goal_distances(m, costs, distances.slice(1, 0, 2)), std::exception);
}

// Speeds, T = 3, 3 agents, the unsafe pattern of GoalDistanceAtTheFirstUnsafeStep: agent 0 first
// unsafe at t = 1 (speed 0.4), agent 1 at t = 0 (0.1), agent 2 at t = 2 (0.7); the mean over all
// nine states is 2.7 / 9 = 0.3, over the three onsets 1.2 / 3 = 0.4.
TEST(EpisodeMetrics, SpeedsOverAllStatesAndAtTheFirstUnsafeStep) {
  const auto costs = first_unsafe_pattern();
  const auto speeds = torch::tensor(
                          {// t = 0: agents 0, 1, 2
                           0.2, 0.1, 0.0,
                           // t = 1
                           0.4, 0.3, 0.5,
                           // t = 2
                           0.2, 0.3, 0.7},
                          torch::kFloat32)
                          .reshape({1, 3, 3});
  auto m = compute_episode_metrics(torch::zeros({1, 3}), costs);
  EXPECT_FALSE(m.mean_speed.has_value());  // no speeds given
  add_speeds(m, costs, speeds);
  ASSERT_TRUE(m.mean_speed && m.first_unsafe_speed);
  EXPECT_NEAR(*m.mean_speed, 0.3, 1e-7);
  EXPECT_NEAR(*m.first_unsafe_speed, 0.4, 1e-7);
  // Nobody unsafe: a mean speed, no speed of the unsafe.
  const auto safe = torch::full({1, 3, 3, 2}, -0.5, torch::kFloat64);
  add_speeds(m, safe, speeds);
  EXPECT_NEAR(*m.mean_speed, 0.3, 1e-7);
  EXPECT_FALSE(m.first_unsafe_speed.has_value());
  EXPECT_THROW(add_speeds(m, costs, speeds.slice(2, 0, 2)), std::exception);
}

// 2 episodes x 3 steps x 2 agents x 2 costs, values chosen so every metric is easy to check.
TEST(EpisodeMetrics, HandComputed) {
  const auto rewards = torch::tensor({-1.0, -2.0, -3.0, 0.5, 0.5, 1.0}).reshape({2, 3});
  // Episode 0: agent 0 touches h = 0.0 at t=1 (unsafe for test.py's h >= 0, safe for the
  // trainer's h >= 1e-6); agent 1 is always negative.
  // Episode 1: agent 1 reaches 0.7 at t=2 in component 1; agent 0 stays negative.
  const auto costs = torch::tensor({// e0 t0
                                    -0.6, -0.7, -0.9, -0.8,
                                    // e0 t1
                                    0.0, -0.5, -0.9, -0.6,
                                    // e0 t2
                                    -0.6, -0.7, -0.9, -0.8,
                                    // e1 t0
                                    -0.6, -0.7, -0.9, -0.8,
                                    // e1 t1
                                    -0.6, -0.7, -0.9, 0.6,
                                    // e1 t2
                                    -0.6, -0.7, -0.9, 0.7})
                         .reshape({2, 3, 2, 2});
  const auto m = compute_episode_metrics(rewards, costs);
  EXPECT_EQ(m.episodes, 2);
  EXPECT_DOUBLE_EQ(m.reward, (-6.0 + 2.0) / 2);
  EXPECT_DOUBLE_EQ(m.reward_min, -6.0);
  EXPECT_DOUBLE_EQ(m.reward_max, 2.0);
  EXPECT_DOUBLE_EQ(m.reward_final, (-3.0 + 1.0) / 2);
  // Σ_t max_{i,c} max(h,0): episode 0 → 0, episode 1 → 0 + 0.6 + 0.7.
  EXPECT_NEAR(m.violation, 1.3 / 2, 1e-6);
  // Trainer: only (e1, agent 1) has max h >= 1e-6.
  EXPECT_DOUBLE_EQ(m.unsafe_frac, 0.25);
  // test.py: (e0, agent 0) with h = 0 counts as unsafe too.
  EXPECT_DOUBLE_EQ(m.safe_rate, 0.5);
  EXPECT_DOUBLE_EQ(m.safe_rate_std, 0.5);
  EXPECT_NEAR(m.max_h, (0.0 + 0.7) / 2, 1e-6);
  EXPECT_NEAR(m.max_h_max, 0.7, 1e-6);
  EXPECT_DOUBLE_EQ(m.max_h_min, 0.0);
  core::MetricsRow row;
  m.add_to(row, "eval/");
  EXPECT_DOUBLE_EQ(row.get("eval/safe_rate"), 0.5);
  EXPECT_DOUBLE_EQ(row.get("eval/reward"), -2.0);
  EXPECT_NEAR(row.get("eval/violation"), 1.3 / 2, 1e-6);
  EXPECT_NEAR(row.get("eval/max_h"), 0.35, 1e-6);
  EXPECT_NEAR(row.get("eval/max_h_max"), 0.7, 1e-6);
  EXPECT_FALSE(row.has("eval/cost"));  // one name per metric (docs/glossary.md)
  // Rewards and costs alone say nothing about the goals.
  EXPECT_FALSE(m.goal_rate.has_value());
  EXPECT_FALSE(row.has("eval/goal_rate"));
  // Per constraint: only component 1 is ever >= 1e-6, for (e1, agent 1) of 4 (episode, agent).
  EXPECT_EQ(m.unsafe_frac_by_cost, (std::vector<double>{0.0, 0.25}));
  EXPECT_FALSE(row.has("eval/unsafe_frac_agent_collisions"));  // no names, no keys
  auto named = m;
  named.cost_names = {"agent collisions", "sector collisions"};
  core::MetricsRow named_row;
  named.add_to(named_row, "eval/");
  EXPECT_EQ(named_row.get("eval/unsafe_frac_agent_collisions"), 0.0);
  EXPECT_EQ(named_row.get("eval/unsafe_frac_sector_collisions"), 0.25);
  named.cost_names = {"agent collisions"};
  EXPECT_THROW(named.add_to(named_row, "eval/"), std::exception);
}

// CountingEnv (goal x = 0, radius 0.5) started from fixed positions whatever the seeds: env b's
// agent i at 3 b + i.
class FixedStartCountingEnv : public testing::CountingEnv {
 public:
  using CountingEnv::CountingEnv;
  core::GraphBatch reset(const std::vector<uint64_t>& seeds) override {
    std::vector<uint64_t> fixed(seeds.size());
    for (size_t b = 0; b < fixed.size(); ++b) fixed[b] = 30 * b;  // x = seed / 10 + i
    return CountingEnv::reset(fixed);
  }
};

// Every agent takes the same action at every step; nothing else is used.
class ConstantActionAlgorithm : public algos::Algorithm {
 public:
  explicit ConstantActionAlgorithm(float action) : action_(action) {}
  algos::Rollout collect(envs::VecEnv&, const std::vector<uint64_t>&) override {
    throw core::Error("unused");
  }
  core::MetricsRow update(const algos::Rollout&, int64_t, envs::VecEnv&) override {
    throw core::Error("unused");
  }
  algos::PolicyFn eval_policy(bool, torch::Generator) override {
    const float a = action_;
    return [a](const core::GraphBatch& graph, const torch::Tensor& state) {
      return algos::PolicyStep{torch::full({graph.num_envs(), graph.num_agents(), 1}, a),
                               torch::Tensor(), state};
    };
  }
  torch::Tensor initial_state(int64_t num_envs, int64_t num_agents) const override {
    return torch::zeros({num_envs, num_agents, 1});
  }
  std::vector<torch::Tensor> parameters() const override { return {}; }
  void save(const std::string&) const override {}
  void load(const std::string&) override {}

 private:
  float action_;
};

TEST(EvaluatePolicy, GoalRateIsTheEnvsShareOnTheFinalState) {
  // 2 episodes of T = 3 steps, 2 agents, a = -1: x_t(b, i) = 3 b + i - t.
  //   t = 0: (0, 1), (3, 4) -> goal rates 1/2, 0
  //   t = 2: (-2, -1), (1, 2) -> 0, 0 (the pre-step state of the last step)
  //   t = 3: (-3, -2), (0, 1) -> 0, 1/2 (the final state, the one that counts)
  FixedStartCountingEnv env(2, 2, 3);
  ConstantActionAlgorithm algorithm(-1.0f);
  const EvalResult eval = evaluate_policy(algorithm, env, EvalOptions{false, 7, 1});
  EXPECT_EQ(eval.episode_goal_rates, (std::vector<double>{0.0, 0.5}));
  ASSERT_TRUE(eval.metrics.goal_rate.has_value());
  EXPECT_DOUBLE_EQ(*eval.metrics.goal_rate, 0.25);
  // Within the agent radius (1 here): (-3, -2) -> 0, (0, 1) -> 1.
  ASSERT_TRUE(eval.metrics.goal_rate_agent_radius.has_value());
  EXPECT_DOUBLE_EQ(*eval.metrics.goal_rate_agent_radius, 0.5);
  // The env is left in the final state.
  EXPECT_TRUE(torch::equal(env.goal_rate(envs::GoalRadius::kReward), torch::tensor({0.0, 0.5}, torch::kFloat64)));
  core::MetricsRow row;
  eval.metrics.add_to(row, "eval/");
  EXPECT_DOUBLE_EQ(row.get("eval/goal_rate"), 0.25);
  EXPECT_DOUBLE_EQ(row.get("eval/goal_rate_agent_radius"), 0.5);
  // Cost x - 0.5 of the pre-step states x_0..x_2: only env 0's agent 0 (max x 0) stays below;
  // the env's one cost name keys the per-constraint share, here unsafe_frac itself.
  EXPECT_EQ(eval.metrics.cost_names, (std::vector<std::string>{"position"}));
  EXPECT_DOUBLE_EQ(row.get("eval/unsafe_frac_position"), 0.75);
  EXPECT_DOUBLE_EQ(row.get("eval/unsafe_frac"), 0.75);
  // Goal distances |x| at the first unsafe steps (all at t = 0: x = 1, 3, 4), and of all 12
  // pre-step (episode, step, agent) states: 0 twice (env 0 at t = 0 and 1), the rest >= 1.
  EXPECT_EQ(eval.metrics.first_unsafe_goal_distance_counts,
            (std::vector<int64_t>{0, 0, 0, 0, 0, 3}));
  ASSERT_EQ(eval.metrics.goal_distance_step_shares.size(), 6u);
  EXPECT_DOUBLE_EQ(eval.metrics.goal_distance_step_shares[0], 2 / 12.0);
  EXPECT_DOUBLE_EQ(eval.metrics.goal_distance_step_shares[5], 10 / 12.0);
  // The video observer still records x_0 .. x_T.
  ASSERT_EQ(eval.videos.size(), 1u);
  EXPECT_EQ(eval.videos[0].size(), 4u);
}

// The normalised cost divides the task cost by the same episodes' cost with every action 0.
// T = 3, reward −Σ_i x_t(i) of the pre-step state, starts (0, 1) and (3, 4):
//   a = −1: env 0 rewards −1, 1, 3 (Σ 3), env 1 −7, −5, −3 (Σ −15): task cost −3 + 15 = 12;
//   a = 0:  env 0 −1 × 3 = −3, env 1 −7 × 3 = −21: idle cost 24  ->  12 / 24 = 0.5.
TEST(EvaluatePolicy, NormalizedCostIsTheTaskCostOverTheIdleEpisodes) {
  FixedStartCountingEnv env(2, 2, 3);
  ConstantActionAlgorithm algorithm(-1.0f);
  EvalOptions options{false, 7, 0};
  const EvalResult plain = evaluate_policy(algorithm, env, options);
  EXPECT_TRUE(std::isnan(plain.normalized_cost));
  EXPECT_TRUE(plain.episode_idle_rewards.empty());
  options.idle_baseline = true;
  const EvalResult eval = evaluate_policy(algorithm, env, options);
  EXPECT_EQ(eval.episode_rewards, (std::vector<double>{3.0, -15.0}));
  EXPECT_EQ(eval.episode_idle_rewards, (std::vector<double>{-3.0, -21.0}));
  EXPECT_DOUBLE_EQ(eval.normalized_cost, 0.5);
  // Standing still at (0, 1) and (3, 4) with cost x - 0.5: only env 0's agent 0 is safe.
  EXPECT_TRUE(std::isnan(plain.idle_safe_rate));
  EXPECT_DOUBLE_EQ(eval.idle_safe_rate, 0.25);
  EXPECT_EQ(eval.episode_goal_rates, plain.episode_goal_rates);  // read before the idle pass
  // The env is left where the idle episodes end: at the starts (0, 1) and (3, 4), goal rates 1/2
  // and 0 (the policy's episodes end at goal rates 0 and 1/2).
  EXPECT_TRUE(torch::equal(env.goal_rate(envs::GoalRadius::kReward), torch::tensor({0.5, 0.0}, torch::kFloat64)));
}

}  // namespace
}  // namespace smarl::experiments
