#include "algos/advantage.h"

#include <gtest/gtest.h>

#include "algos/ppo_loss.h"
#include "algos/schedule.h"

namespace smarl::algos {
namespace {

torch::Tensor t64(std::vector<double> values, std::vector<int64_t> shape) {
  return torch::tensor(values, torch::kFloat64).reshape(shape);
}

TEST(Advantage, NormalizeOverTimeUsesPopulationStdPerRow) {
  const auto x = t64({1, 2, 3, 2, 2, 2}, {2, 3});
  const auto y = normalize_over_time(x);
  const double s = std::sqrt(2.0 / 3.0);
  EXPECT_NEAR(y[0][0].item<double>(), -1.0 / s, 1e-7);
  EXPECT_NEAR(y[0][1].item<double>(), 0.0, 1e-12);
  EXPECT_NEAR(y[0][2].item<double>(), 1.0 / s, 1e-7);
  EXPECT_EQ(y[1].abs().max().item<double>(), 0.0);  // constant row: 0 / (0 + 1e-8)
  // Trailing axes are normalised separately.
  const auto z = normalize_over_time(t64({1, 10, 3, 10}, {1, 2, 2}));
  EXPECT_NEAR(z[0][0][0].item<double>(), -1.0, 1e-7);
  EXPECT_NEAR(z[0][0][1].item<double>(), 0.0, 1e-12);
}

// A hand-built batch (1 env, 2 steps, 2 agents, 2 costs), α = 1, dt = 0.1, eps = 0.01, w = 2.
// ḣ(t,i,c) = (V_{t+1} − V_t)/0.1 + V_t:
//   t0 a0: [-1.5, -1.4] safe, cbf 0          t0 a1: [1.2, -0.3] unsafe, cbf 1.21
//   t1 a0: [-0.6, 1.5] unsafe, cbf 1.51      t1 a1: [-1.7, -0.005] safe, cbf 0.005
TEST(Advantage, CbfAdvantageUsesCostAdvantageOnSafeRowsAndCbfTermElsewhere) {
  const auto barrier = t64({-0.5, -0.4, 0.2, -0.3,  //
                            -0.6, -0.5, 0.3, -0.3,  //
                            -0.6, -0.3, 0.1, -0.2705},
                           {1, 3, 2, 2});
  const auto a_l = t64({0.7, -1.2}, {1, 2});
  const auto out = cbf_advantage(a_l, barrier, 2.0, CbfConditionConfig{1.0, 0.01, 0.1});
  EXPECT_NEAR(out.cbf_derivative[0][0][1][0].item<double>(), 1.2, 1e-9);
  EXPECT_NEAR(out.cbf_derivative[0][1][1][1].item<double>(), -0.005, 1e-9);
  EXPECT_TRUE(out.is_safe[0][0][0].item<bool>());
  EXPECT_FALSE(out.is_safe[0][0][1].item<bool>());
  EXPECT_FALSE(out.is_safe[0][1][0].item<bool>());
  EXPECT_TRUE(out.is_safe[0][1][1].item<bool>());
  EXPECT_NEAR(out.advantage[0][0][0].item<double>(), -0.7, 1e-9);
  EXPECT_NEAR(out.advantage[0][0][1].item<double>(), -2.42, 1e-9);
  EXPECT_NEAR(out.advantage[0][1][0].item<double>(), -3.02, 1e-9);
  EXPECT_NEAR(out.advantage[0][1][1].item<double>(), 1.19, 1e-9);  // −(−1.2 + 2·0.005)
  EXPECT_DOUBLE_EQ(out.safe_fraction, 0.5);
}

TEST(Schedule, CbfWeightDoublesAtHalfAndThreeQuarters) {
  const auto schedule = PiecewiseConstantSchedule::half_and_three_quarters(1.0, 200, 2.0);
  EXPECT_EQ(schedule.value(0), 1.0);
  EXPECT_EQ(schedule.value(98), 1.0);   // 49%
  EXPECT_EQ(schedule.value(100), 2.0);  // 50%: the boundary step is already scaled
  EXPECT_EQ(schedule.value(149), 2.0);
  EXPECT_EQ(schedule.value(150), 4.0);  // 75%
  EXPECT_EQ(schedule.value(200), 4.0);
  const auto cost = PiecewiseConstantSchedule::half_and_three_quarters(0.5, 101, 5.0);
  EXPECT_EQ(cost.value(49), 0.5);  // int(50.5) = 50
  EXPECT_EQ(cost.value(50), 2.5);
  EXPECT_DOUBLE_EQ(cost.value(75), 12.5);  // int(75.75) = 75
  EXPECT_EQ(PiecewiseConstantSchedule(3.0).value(1000000), 3.0);
}

// ratios 1.5, 0.5, 1.1, 0.9 with A = 1, 1, −1, −2 and ε = 0.25:
//   max(−rA, −clip(r)A) = −1.25 (clipped), −0.5, 1.1, 1.8 → mean 0.2875.
TEST(PpoLoss, HandComputedClippedSurrogate) {
  const auto old = t64({-1.0, -2.0, -0.5, -3.0}, {1, 4});
  auto log_ratio = torch::log(t64({1.5, 0.5, 1.1, 0.9}, {1, 4}));
  auto log_new = (old + log_ratio).clone().requires_grad_(true);
  const auto adv = t64({1, 1, -1, -2}, {1, 4});
  const auto entropy = t64({1, 2, 3, 4}, {1, 4});
  const auto out = ppo_policy_loss(log_new, old, adv, entropy, PpoLossConfig{0.25, 0.01});
  EXPECT_NEAR(out.policy_loss, 0.2875, 1e-12);
  EXPECT_NEAR(out.loss.item<double>(), 0.2875 - 0.025, 1e-12);
  EXPECT_DOUBLE_EQ(out.clip_frac, 0.25);
  EXPECT_NEAR(out.total_variation, 0.15, 1e-12);
  EXPECT_DOUBLE_EQ(out.log_pi_min, -3.0);
  EXPECT_DOUBLE_EQ(out.entropy, 2.5);
  out.loss.backward();
  // d/dlogπ of −r·A/4 is −r·A/4 where unclipped; 0 where the clipped term wins.
  const auto grad = log_new.grad();
  EXPECT_NEAR(grad[0][0].item<double>(), 0.0, 1e-12);
  EXPECT_NEAR(grad[0][1].item<double>(), -0.125, 1e-12);
  EXPECT_NEAR(grad[0][2].item<double>(), 1.1 / 4, 1e-12);
  EXPECT_NEAR(grad[0][3].item<double>(), 1.8 / 4, 1e-12);
}

}  // namespace
}  // namespace smarl::algos
