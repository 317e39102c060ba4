#include "algos/network_optimizer.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "algos/minibatch_steps.h"
#include "core/errors.h"
#include "tests/testing/local_ranks.h"

namespace smarl::algos {
namespace {

TEST(NetworkOptimizer, ClipsByGlobalNormAndReportsThePreClipNorm) {
  auto w = torch::zeros({2}, torch::requires_grad());
  auto b = torch::zeros({1}, torch::requires_grad());
  NetworkOptimizer optimizer({w, b}, NetworkOptimizerConfig{0.1, 2.0});
  // loss = 3 w0 + 4 w1 + 12 b: gradient norm 13, clipped to 2 → scale 2/13.
  (3 * w[0] + 4 * w[1] + 12 * b[0]).backward();
  const auto info = optimizer.step();
  EXPECT_FALSE(info.skipped);
  EXPECT_NEAR(info.grad_norm, 13.0, 1e-6);
  EXPECT_NEAR(w.grad()[0].item<float>(), 3.0 * 2 / 13, 1e-6);
  EXPECT_NEAR(w.grad()[1].item<float>(), 4.0 * 2 / 13, 1e-6);
  // Adam's first step moves each coordinate by lr·g/(|g| + eps) ≈ lr against the gradient.
  EXPECT_NEAR(w[0].item<float>(), -0.1, 1e-6);
  EXPECT_NEAR(b[0].item<float>(), -0.1, 1e-6);
  EXPECT_EQ(optimizer.steps_taken(), 1);
}

// Σ x² in float64 by hand: 1 + 4 + ... + 49 = 140 over 7 entries (4 partial sums and a tail of 3);
// 0.1f is not 0.1, and its square is taken in float64: (double)0.1f² · 1,000 summands.
TEST(NetworkOptimizer, SumOfSquaresIsFloat64OverEveryEntry) {
  EXPECT_EQ(sum_of_squares(torch::arange(1, 8, torch::kFloat32)), 140.0);
  EXPECT_EQ(sum_of_squares(torch::arange(1, 8, torch::kFloat64).view({7, 1}).t()), 140.0);
  const double tenth = static_cast<double>(0.1f);
  EXPECT_NEAR(sum_of_squares(torch::full({1000}, 0.1f)), 1000 * tenth * tenth, 1e-12);
  EXPECT_EQ(sum_of_squares(torch::zeros({0})), 0.0);
  // float32's largest squared does not overflow float64; a NaN or an infinity is kept.
  const float big = std::numeric_limits<float>::max();
  EXPECT_DOUBLE_EQ(sum_of_squares(torch::full({2}, big)),
                   2.0 * static_cast<double>(big) * static_cast<double>(big));
  EXPECT_TRUE(std::isnan(sum_of_squares(torch::tensor({1.0f, NAN, 2.0f, 3.0f, 4.0f}))));
  EXPECT_TRUE(std::isinf(sum_of_squares(torch::tensor({INFINITY}))));
  EXPECT_THROW(sum_of_squares(torch::ones({2}, torch::kInt64)), core::InternalError);
}

TEST(NetworkOptimizer, NonFiniteGradientSkipsTheStepAndKeepsAdamState) {
  auto w = torch::ones({2}, torch::requires_grad());
  NetworkOptimizer optimizer({w}, NetworkOptimizerConfig{0.1, 2.0});
  (w * torch::tensor({1.0f, 1.0f})).sum().backward();
  optimizer.step();
  const auto after_first = w.detach().clone();
  optimizer.zero_grad();
  (w * torch::tensor({std::nanf(""), 1.0f})).sum().backward();
  const auto info = optimizer.step();
  EXPECT_TRUE(info.skipped);
  EXPECT_TRUE(torch::equal(w.detach(), after_first));
  EXPECT_EQ(optimizer.skipped_in_a_row(), 1);
  EXPECT_EQ(optimizer.skipped_total(), 1);
  EXPECT_EQ(optimizer.steps_taken(), 1);
  // The next finite step continues from Adam's state after the first step: the second step of
  // Adam with the same gradient moves by lr again (m̂ = g, v̂ = g² for a constant gradient).
  optimizer.zero_grad();
  (w * torch::tensor({1.0f, 1.0f})).sum().backward();
  EXPECT_FALSE(optimizer.step().skipped);
  EXPECT_EQ(optimizer.skipped_in_a_row(), 0);
  EXPECT_NEAR(w[0].item<float>(), 1.0 - 0.2, 1e-6);
  auto& state = static_cast<torch::optim::AdamParamState&>(
      *optimizer.adam().state().at(c10::guts::to_string(w.unsafeGetTensorImpl())));
  EXPECT_EQ(state.step(), 2);
}

// Two ranks: the step uses the mean of their gradients (a parameter one rank did not use counts
// as a zero gradient there, one no rank used keeps no gradient), so both clip, step and end alike.
TEST(NetworkOptimizer, RanksStepWithTheirMeanGradient) {
  testing::run_local_ranks("optimizer_mean", 2, [](std::shared_ptr<core::Communicator> ranks) {
    auto w = torch::zeros({2}, torch::requires_grad());
    auto b = torch::zeros({1}, torch::requires_grad());
    auto unused = torch::zeros({1}, torch::requires_grad());  // no rank's loss uses it
    NetworkOptimizer optimizer({w, b, unused}, NetworkOptimizerConfig{0.1, 2.0, ranks});
    // Rank 0: gradient (1, 2 | 12); rank 1: (3, 2 | unused). Mean (2, 2 | 6), norm √44.
    if (ranks->rank() == 0) {
      (1 * w[0] + 2 * w[1] + 12 * b[0]).backward();
    } else {
      (3 * w[0] + 2 * w[1]).backward();
    }
    const auto info = optimizer.step();
    EXPECT_FALSE(info.skipped);
    EXPECT_NEAR(info.grad_norm, std::sqrt(44.0), 1e-6);
    const double scale = 2.0 / std::sqrt(44.0);
    EXPECT_NEAR(w.grad()[0].item<float>(), 2 * scale, 1e-6);
    EXPECT_NEAR(w.grad()[1].item<float>(), 2 * scale, 1e-6);
    EXPECT_NEAR(b.grad()[0].item<float>(), 6 * scale, 1e-6);
    EXPECT_NEAR(w[0].item<float>(), -0.1, 1e-6);
    EXPECT_FALSE(unused.grad().defined());  // as in one process: Adam skips it
    EXPECT_EQ(unused.item<float>(), 0.0f);
    // A non-finite gradient on one rank makes every rank skip.
    optimizer.zero_grad();
    const float poison = ranks->rank() == 1 ? std::nanf("") : 1.0f;
    (poison * w[0] + w[1] + b[0]).backward();
    const auto before = w.detach().clone();
    EXPECT_TRUE(optimizer.step().skipped);
    EXPECT_TRUE(torch::equal(w.detach(), before));
  });
}

// Two networks stepped together on two ranks take one average for both, and each gets what
// stepping it alone gives: its own mean gradient, norm and clipping. Net a: rank 0 (1, 2), rank 1
// (3, 2) -> mean (2, 2), norm √8 > 2, clipped by 2/√8. Net b: rank 0 (4), rank 1 unused (zero)
// -> mean 2, norm 2, not clipped; its second parameter no rank uses keeps no gradient.
TEST(NetworkOptimizer, StepTogetherAveragesEveryNetworkOnceAndStepsEachAsAlone) {
  testing::run_local_ranks("optimizer_together", 2, [](std::shared_ptr<core::Communicator> ranks) {
    auto a = torch::zeros({2}, torch::requires_grad());
    auto b = torch::zeros({1}, torch::requires_grad());
    auto unused = torch::zeros({1}, torch::requires_grad());
    NetworkOptimizer first({a}, NetworkOptimizerConfig{0.1, 2.0, ranks});
    NetworkOptimizer second({b, unused}, NetworkOptimizerConfig{0.1, 2.0, ranks});
    first.backward(ranks->rank() == 0 ? 1 * a[0] + 2 * a[1] : 3 * a[0] + 2 * a[1]);
    if (ranks->rank() == 0) second.backward(4 * b[0]);
    const double before = ranks->seconds_in_collectives();
    const auto infos = NetworkOptimizer::step_together({&first, &second});
    EXPECT_GT(ranks->seconds_in_collectives(), before);
    ASSERT_EQ(infos.size(), 2u);
    EXPECT_NEAR(infos[0].grad_norm, std::sqrt(8.0), 1e-6);
    EXPECT_NEAR(a.grad()[0].item<float>(), 2 * 2 / std::sqrt(8.0), 1e-6);
    EXPECT_NEAR(infos[1].grad_norm, 2.0, 1e-6);
    EXPECT_NEAR(b.grad()[0].item<float>(), 2.0, 1e-6);
    EXPECT_FALSE(unused.grad().defined());
    EXPECT_NEAR(a[0].item<float>(), -0.1, 1e-6);  // Adam's first step: lr against the gradient
    EXPECT_NEAR(b[0].item<float>(), -0.1, 1e-6);
    EXPECT_EQ(first.steps_taken(), 1);
    EXPECT_EQ(second.steps_taken(), 1);
  });
}

TEST(NetworkOptimizer, StepTogetherRefusesAnOptimiserTwiceAndAnEmptyList) {
  auto w = torch::zeros({1}, torch::requires_grad());
  NetworkOptimizer optimizer({w}, NetworkOptimizerConfig{0.1, 2.0});
  EXPECT_THROW(NetworkOptimizer::step_together({&optimizer, &optimizer}), core::InternalError);
  EXPECT_THROW(NetworkOptimizer::step_together({}), core::InternalError);
  MinibatchSteps steps;
  steps.add(optimizer, [](const OptimizerStepInfo&, core::MetricsRow&) {});
  EXPECT_THROW(steps.add(optimizer, [](const OptimizerStepInfo&, core::MetricsRow&) {}),
               core::InternalError);
}

// The records run after every step, in the order added, so the row's keys come in the order of
// stepping the networks one by one.
TEST(MinibatchSteps, StepsEveryOptimiserThenRecordsInTheOrderAdded) {
  auto u = torch::zeros({1}, torch::requires_grad());
  auto v = torch::zeros({1}, torch::requires_grad());
  NetworkOptimizer first({u}, NetworkOptimizerConfig{0.1, 2.0});
  NetworkOptimizer second({v}, NetworkOptimizerConfig{0.1, 2.0});
  MinibatchSteps steps;
  first.backward(3 * u[0]);
  steps.add(first, [&](const OptimizerStepInfo& info, core::MetricsRow& row) {
    EXPECT_EQ(second.steps_taken(), 1);  // both stepped before any record
    row.set("first/grad_norm", info.grad_norm);
  });
  second.backward(-1 * v[0]);
  steps.add(second, [](const OptimizerStepInfo& info, core::MetricsRow& row) {
    row.set("second/grad_norm", info.grad_norm);
  });
  core::MetricsRow row;
  steps.step(row);
  EXPECT_TRUE(steps.empty());
  ASSERT_EQ(row.items().size(), 2u);
  EXPECT_EQ(row.items()[0].first, "first/grad_norm");
  EXPECT_DOUBLE_EQ(row.items()[0].second, 3.0);
  EXPECT_EQ(row.items()[1].first, "second/grad_norm");
  EXPECT_DOUBLE_EQ(row.items()[1].second, 1.0);
  EXPECT_NEAR(u.item<float>(), -0.1, 1e-6);
  EXPECT_NEAR(v.item<float>(), 0.1, 1e-6);
}

}  // namespace
}  // namespace smarl::algos
