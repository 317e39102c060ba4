#include "experiments/episode_metrics.h"

#include <gtest/gtest.h>

namespace smarl::experiments {
namespace {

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
}

}  // namespace
}  // namespace smarl::experiments
