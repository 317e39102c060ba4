#include "algos/network_optimizer.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace smarl::algos
