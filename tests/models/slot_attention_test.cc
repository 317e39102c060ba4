// The fused slot attention against a hand-computed case, the unfused LibTorch form and finite
// differences.
#include <gtest/gtest.h>

#include <cmath>

#include "models/slot_attention.h"
#include "tests/models/test_graphs.h"

namespace smarl::models {
namespace {

double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

struct Inputs {
  torch::Tensor q, x, e, mask;
};

// R receivers, H heads, K slots, F features, E edge features; receiver 1 has no real slot.
Inputs random_inputs(int64_t R, int64_t H, int64_t K, int64_t F, int64_t E, torch::Dtype dtype) {
  const auto options = torch::TensorOptions().dtype(dtype);
  Inputs in{torch::randn({R, H, F}, options) * 2, torch::randn({R, K, F}, options),
            torch::randn({R, K, E}, options), torch::rand({R, K}) < 0.6};
  in.mask[1].fill_(false);
  in.mask[0].fill_(true);
  return in;
}

TEST(SlotAttention, HandComputedReceiver) {
  // One head, one feature: logits q·x = 0, ln 2 and (masked) 5 -> α = 1/3, 2/3, 0.
  const auto q = torch::ones({1, 1, 1}, torch::kFloat64);
  const auto x = torch::tensor({0.0, std::log(2.0), 5.0}, torch::kFloat64).view({1, 3, 1});
  const auto e = torch::tensor({3.0, 6.0, 100.0}, torch::kFloat64).view({1, 3, 1});
  const auto mask = torch::tensor({true, true, false}).view({1, 3});
  const auto out = slot_attention(q, x, e, mask);
  EXPECT_NEAR(out.alpha[0][0][0].item<double>(), 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(out.alpha[0][0][1].item<double>(), 2.0 / 3.0, 1e-15);
  EXPECT_EQ(out.alpha[0][0][2].item<double>(), 0.0);
  EXPECT_NEAR(out.pooled[0][0][0].item<double>(), 2.0 / 3.0 * std::log(2.0), 1e-15);  // Σ α x
  EXPECT_NEAR(out.pooled[0][0][1].item<double>(), 1.0 + 4.0, 1e-14);                  // Σ α e
  EXPECT_NEAR(out.pooled[0][0][2].item<double>(), 1.0, 1e-15);                        // Σ α
}

// Every row width the kernel compiles separately (F = 7 and 32 with E = 4) and one it reads at
// run time (F = 13, E = 3), in both floating types.
TEST(SlotAttention, EqualsTheUnfusedFormWithItsGradients) {
  const std::pair<int64_t, int64_t> widths[] = {{7, 4}, {32, 4}, {13, 3}};
  for (const auto& [F, E] : widths) {
    for (const auto dtype : {torch::kFloat64, torch::kFloat32}) {
      SCOPED_TRACE("F " + std::to_string(F) + ", E " + std::to_string(E));
      torch::manual_seed(11);
      const Inputs in = random_inputs(37, 3, 14, F, E, dtype);
      const double tolerance = dtype == torch::kFloat64 ? 1e-12 : 2e-5;
      const auto weights = torch::randn({37, 3, F + E + 1}, torch::TensorOptions().dtype(dtype));
      std::vector<torch::Tensor> grads[2];
      torch::Tensor pooled[2], alpha[2];
      for (int fused = 0; fused < 2; ++fused) {
        auto q = in.q.clone().requires_grad_(true), x = in.x.clone().requires_grad_(true),
             e = in.e.clone().requires_grad_(true);
        const auto out =
            fused ? slot_attention(q, x, e, in.mask) : slot_attention_unfused(q, x, e, in.mask);
        (out.pooled * weights).sum().backward();
        pooled[fused] = out.pooled.detach();
        alpha[fused] = out.alpha;
        grads[fused] = {q.grad(), x.grad(), e.grad()};
      }
      EXPECT_LT(max_abs_diff(pooled[1], pooled[0]), tolerance);
      EXPECT_LT(max_abs_diff(alpha[1], alpha[0]), tolerance);
      for (int i = 0; i < 3; ++i) {
        EXPECT_LT(max_abs_diff(grads[1][i], grads[0][i]), tolerance) << i;
      }
      // The receiver without a real slot: nothing pooled, nothing flows back.
      EXPECT_EQ(pooled[1][1].abs().sum().item<double>(), 0.0);
      EXPECT_EQ(grads[1][0][1].abs().sum().item<double>(), 0.0);
      EXPECT_EQ(grads[1][1][1].abs().sum().item<double>(), 0.0);
      EXPECT_FALSE(alpha[1].requires_grad());
    }
  }
}

// Receivers are independent and each chunk of the parallel loop has its own scratch: 400 rows
// (over three chunks of 128) on two threads give the same bits as on one, forward and backward.
TEST(SlotAttention, SameBitsOnOneAndTwoThreads) {
  torch::manual_seed(5);
  const Inputs in = random_inputs(400, 3, 14, 32, 4, torch::kFloat32);
  const auto weights = torch::randn({400, 3, 32 + 4 + 1});
  const int threads_before = torch::get_num_threads();
  std::vector<torch::Tensor> results[2];
  for (int threads = 1; threads <= 2; ++threads) {
    torch::set_num_threads(threads);
    auto q = in.q.clone().requires_grad_(true), x = in.x.clone().requires_grad_(true),
         e = in.e.clone().requires_grad_(true);
    const auto out = slot_attention(q, x, e, in.mask);
    (out.pooled * weights).sum().backward();
    results[threads - 1] = {out.pooled.detach(), out.alpha, q.grad(), x.grad(), e.grad()};
  }
  torch::set_num_threads(threads_before);
  for (size_t i = 0; i < results[0].size(); ++i) {
    EXPECT_TRUE(torch::equal(results[0][i], results[1][i])) << i;
  }
}

TEST(SlotAttention, GradientsMatchFiniteDifferences) {
  torch::manual_seed(12);
  const Inputs in = random_inputs(4, 2, 5, 3, 2, torch::kFloat64);
  const auto weights = torch::randn({4, 2, 3 + 2 + 1}, torch::kFloat64);
  const auto loss = [&](const torch::Tensor& q, const torch::Tensor& x, const torch::Tensor& e) {
    return (slot_attention(q, x, e, in.mask).pooled * weights).sum();
  };
  using testing::gradcheck_error;
  EXPECT_LT(gradcheck_error([&](const torch::Tensor& q) { return loss(q, in.x, in.e); }, in.q),
            1e-7);
  EXPECT_LT(gradcheck_error([&](const torch::Tensor& x) { return loss(in.q, x, in.e); }, in.x),
            1e-7);
  EXPECT_LT(gradcheck_error([&](const torch::Tensor& e) { return loss(in.q, in.x, e); }, in.e),
            1e-7);
}

TEST(SlotAttention, RejectsMismatchedInputs) {
  const Inputs in = random_inputs(3, 2, 4, 3, 2, torch::kFloat32);
  EXPECT_THROW(slot_attention(in.q, in.x.narrow(1, 0, 3), in.e, in.mask), std::exception);
  EXPECT_THROW(slot_attention(in.q, in.x, in.e, in.mask.to(torch::kFloat32)), std::exception);
  EXPECT_THROW(slot_attention(in.q.to(torch::kFloat64), in.x, in.e, in.mask), std::exception);
}

}  // namespace
}  // namespace smarl::models
