#include "algos/network_optimizer.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace smarl::algos
