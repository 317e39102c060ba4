// The fused LayerNorm against a hand-computed row, LibTorch's layer_norm (values and gradients)
// and finite differences.
#include <gtest/gtest.h>

#include <cmath>

#include "models/layer_norm.h"
#include "tests/models/test_graphs.h"

namespace smarl::models {
namespace {

double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

// Relative to the reference's largest magnitude: ∂γ and ∂β are sums over every row.
double max_relative_diff(const torch::Tensor& a, const torch::Tensor& reference) {
  return max_abs_diff(a, reference) / std::max(1.0, reference.abs().max().item<double>());
}

TEST(LayerNorm, HandComputedRow) {
  // x = (1, 2, 3, 6): mean 3, biased variance (4 + 1 + 0 + 9) / 4 = 3.5.
  const auto x = torch::tensor({1.0, 2.0, 3.0, 6.0}, torch::kFloat64).view({1, 4});
  const auto gamma = torch::tensor({1.0, 2.0, 1.0, 0.5}, torch::kFloat64);
  const auto beta = torch::tensor({0.0, 0.0, 1.0, 0.0}, torch::kFloat64);
  const auto y = layer_norm(x, gamma, beta, 0.5);  // r = 1 / sqrt(3.5 + 0.5) = 0.5
  const double expected[] = {-2 * 0.5 * 1.0, -1 * 0.5 * 2.0, 0.0 + 1.0, 3 * 0.5 * 0.5};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(y[0][i].item<double>(), expected[i], 1e-15) << i;
}

TEST(LayerNorm, EqualsLibTorchsWithGradients) {
  for (const auto dtype : {torch::kFloat64, torch::kFloat32}) {
    torch::manual_seed(21);
    const auto options = torch::TensorOptions().dtype(dtype);
    // 700 rows: several blocks of the parameter gradients' partial sums, the last one partial.
    const auto x0 = torch::randn({7, 100, 64}, options) * 3 + 1;
    const auto w0 = torch::randn({64}, options), b0 = torch::randn({64}, options);
    const auto g = torch::randn({7, 100, 64}, options);
    torch::Tensor outputs[2];
    std::vector<torch::Tensor> grads[2];
    for (int fused = 0; fused < 2; ++fused) {
      auto x = x0.clone().requires_grad_(true), w = w0.clone().requires_grad_(true),
           b = b0.clone().requires_grad_(true);
      const auto y = fused ? layer_norm(x, w, b, 1e-6) : torch::layer_norm(x, {64}, w, b, 1e-6);
      (y * g).sum().backward();
      outputs[fused] = y.detach();
      grads[fused] = {x.grad(), w.grad(), b.grad()};
    }
    const double tolerance = dtype == torch::kFloat64 ? 1e-11 : 1e-5;
    EXPECT_LT(max_abs_diff(outputs[1], outputs[0]), tolerance);
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(max_relative_diff(grads[1][i], grads[0][i]), tolerance) << i;
    }
  }
}

// Rows are normalised in interleaved blocks of eight (each row its own running sums, in its own
// order): a block's rows get the same bits as the same rows normalised one at a time (the path of
// the rows past the last block), output and ∂x, with and without the ReLU, for both floating
// types and an odd width.
TEST(LayerNorm, RowsInBlocksGiveTheSameBitsAsOneRowAtATime) {
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    for (const int64_t W : {64, 5}) {
      for (const bool relu : {false, true}) {
        SCOPED_TRACE("W " + std::to_string(W) + (relu ? ", relu" : ""));
        torch::manual_seed(25);
        const auto options = torch::TensorOptions().dtype(dtype);
        const int64_t R = 8 * 25 + 3;
        const auto x0 = torch::randn({R, W}, options) * 3 + 1;
        const auto w = torch::randn({W}, options), b = torch::randn({W}, options);
        const auto g = torch::randn({R, W}, options);
        const auto norm = [&](const torch::Tensor& x) {
          return relu ? layer_norm_relu(x, w, b, 1e-5) : layer_norm(x, w, b, 1e-5);
        };
        auto x = x0.clone().requires_grad_(true);
        const auto y = norm(x);
        (y * g).sum().backward();
        for (int64_t r = 0; r < R; ++r) {
          auto row = x0.narrow(0, r, 1).clone().requires_grad_(true);
          const auto y_row = norm(row);
          (y_row * g.narrow(0, r, 1)).sum().backward();
          ASSERT_TRUE(torch::equal(y_row, y.narrow(0, r, 1))) << "row " << r;
          ASSERT_TRUE(torch::equal(row.grad(), x.grad().narrow(0, r, 1))) << "row " << r;
        }
      }
    }
  }
}

// The fused ReLU is the same function as torch::relu after the fused LayerNorm, bit for bit, in
// the output and all three gradients, also where the LayerNorm's output is exactly 0 (a constant
// row has x̂ = 0, so its outputs are β: 0 in the first 8 columns), where the ReLU's gradient is 0.
TEST(LayerNorm, WithReluEqualsReluAfterItBitwise) {
  torch::manual_seed(24);
  auto x0 = torch::randn({700, 64}) * 3 + 1;
  x0[5].fill_(2.0f);
  const auto w0 = torch::randn({64}).abs() + 0.1;
  auto b0 = torch::randn({64});
  b0.narrow(0, 0, 8).zero_();
  const auto g = torch::randn({700, 64});
  torch::Tensor outputs[2];
  std::vector<torch::Tensor> grads[2];
  for (int fused = 0; fused < 2; ++fused) {
    auto x = x0.clone().requires_grad_(true), w = w0.clone().requires_grad_(true),
         b = b0.clone().requires_grad_(true);
    const auto y = fused ? layer_norm_relu(x, w, b, 1e-6) : torch::relu(layer_norm(x, w, b, 1e-6));
    (y * g).sum().backward();
    outputs[fused] = y.detach();
    grads[fused] = {x.grad(), w.grad(), b.grad()};
  }
  EXPECT_TRUE(torch::equal(outputs[1], outputs[0]));
  EXPECT_GT((outputs[1] == 0).sum().item<int64_t>(), 700 * 64 / 4);  // the ReLU cuts
  EXPECT_TRUE(torch::equal(outputs[1][5].narrow(0, 0, 8), torch::zeros({8})));
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(torch::equal(grads[1][i], grads[0][i])) << i;
}

TEST(LayerNorm, GradientsMatchFiniteDifferences) {
  torch::manual_seed(22);
  const auto x = torch::randn({5, 6}, torch::kFloat64);
  const auto w = torch::randn({6}, torch::kFloat64), b = torch::randn({6}, torch::kFloat64);
  const auto weights = torch::randn({5, 6}, torch::kFloat64);
  using testing::gradcheck_error;
  EXPECT_LT(
      gradcheck_error(
          [&](const torch::Tensor& v) { return (layer_norm(v, w, b, 1e-3) * weights).sum(); }, x),
      1e-7);
  EXPECT_LT(
      gradcheck_error(
          [&](const torch::Tensor& v) { return (layer_norm(x, v, b, 1e-3) * weights).sum(); }, w),
      1e-7);
  EXPECT_LT(
      gradcheck_error(
          [&](const torch::Tensor& v) { return (layer_norm(x, w, v, 1e-3) * weights).sum(); }, b),
      1e-7);
}

TEST(LayerNorm, ModuleKeepsLibTorchsParameterNames) {
  LayerNorm norm(8, 1e-6);
  const auto params = norm->named_parameters();
  ASSERT_EQ(params.size(), 2u);
  EXPECT_TRUE(params.contains("weight"));
  EXPECT_TRUE(params.contains("bias"));
  EXPECT_EQ(params["weight"].sum().item<double>(), 8.0);
  EXPECT_EQ(params["bias"].abs().sum().item<double>(), 0.0);
  EXPECT_THROW(layer_norm(torch::randn({3, 8}), torch::ones({7}), torch::zeros({8}), 1e-6),
               std::exception);
}

}  // namespace
}  // namespace smarl::models
