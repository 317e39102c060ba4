// bias_message_relu_ against LibTorch's add_, add_ into a narrow view and relu_: the same bits
// (signed zeros included) in the output and in every gradient, with −0, +0 and NaN sums; the
// same without gradients; and rejected shapes.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "models/bias_message_relu.h"
#include "tests/testing/same_bits.h"

namespace smarl::models {
namespace {

using smarl::testing::same_bits;

struct Result {
  torch::Tensor y, grad_product, grad_bias, grad_message;
};

Result run(bool fused, const torch::Tensor& product0, const torch::Tensor& bias0,
           const torch::Tensor& message0, const torch::Tensor& grad_y) {
  auto leaf = product0.clone().requires_grad_(true);
  auto bias = bias0.clone().requires_grad_(true), message = message0.clone().requires_grad_(true);
  auto product = leaf * 1.0;  // a non-leaf, as a matmul's output
  torch::Tensor y;
  if (fused) {
    y = bias_message_relu_(product, bias, message);
  } else {
    product.add_(bias);
    product.narrow(1, 0, message.size(1)).add_(message);
    y = torch::relu_(product);
  }
  y.backward(grad_y);
  return {y.detach().clone(), leaf.grad(), bias.grad(), message.grad()};
}

TEST(BiasMessageRelu, SameBitsAsLibTorchsOps) {
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    torch::manual_seed(7);
    const auto options = torch::TensorOptions().dtype(dtype);
    const int64_t B = 40, V = 9, N = 3, d = 13;
    auto product = torch::randn({B, V, d}, options);
    auto bias = torch::randn({d}, options);
    auto message = torch::randn({B, N, d}, options);
    // Exact zeros and a NaN at the ReLU: −0 + −0 = −0 (kept by the ReLU, its gradient cut), 1 − 1
    // = +0, and NaN (passed through, its gradient kept).
    bias[0] = -0.0;
    product[0][5][0] = -0.0;
    product[1][1][0] = -0.0;
    message[1][1][0] = -0.0;
    bias[1] = 1.0;
    product[2][6][1] = -1.0;
    product[3][4][2] = std::numeric_limits<double>::quiet_NaN();
    const auto grad_y = torch::randn({B, V, d}, options);
    const Result fused = run(true, product, bias, message, grad_y);
    const Result plain = run(false, product, bias, message, grad_y);
    EXPECT_TRUE(same_bits(fused.y, plain.y));
    EXPECT_TRUE(same_bits(fused.grad_product, plain.grad_product));
    EXPECT_TRUE(same_bits(fused.grad_bias, plain.grad_bias));
    EXPECT_TRUE(same_bits(fused.grad_message, plain.grad_message));
    // By hand: −0 passes the ReLU as −0 and cuts its gradient; NaN passes and keeps it.
    EXPECT_TRUE(std::signbit(fused.y[0][5][0].item<double>()));
    EXPECT_EQ(fused.grad_product[0][5][0].item<double>(), 0.0);
    EXPECT_TRUE(std::isnan(fused.y[3][4][2].item<double>()));
    EXPECT_EQ(fused.grad_product[3][4][2].item<double>(), grad_y[3][4][2].item<double>());
    // An agent row's output is relu((p + b) + m), a node row's relu(p + b).
    const double agent = ((product[4][2][3] + bias[3]) + message[4][2][3]).item<double>();
    EXPECT_EQ(fused.y[4][2][3].item<double>(), agent > 0 ? agent : 0.0);
    const double node = (product[4][7][3] + bias[3]).item<double>();
    EXPECT_EQ(fused.y[4][7][3].item<double>(), node > 0 ? node : 0.0);
  }
}

TEST(BiasMessageRelu, WithoutGradientsInPlace) {
  torch::manual_seed(8);
  auto product = torch::randn({5, 6, 4});
  const auto bias = torch::randn({4}), message = torch::randn({5, 2, 4});
  auto expected = product.clone();
  expected.add_(bias);
  expected.narrow(1, 0, 2).add_(message);
  expected.relu_();
  torch::NoGradGuard no_grad;
  const auto y = bias_message_relu_(product, bias, message);
  EXPECT_TRUE(same_bits(y, expected));
  EXPECT_TRUE(y.is_same(product));
}

TEST(BiasMessageRelu, RejectsBadShapes) {
  auto product = torch::randn({5, 6, 4});
  EXPECT_THROW(bias_message_relu_(product, torch::randn({3}), torch::randn({5, 2, 4})),
               std::exception);
  EXPECT_THROW(bias_message_relu_(product, torch::randn({4}), torch::randn({5, 7, 4})),
               std::exception);
  EXPECT_THROW(bias_message_relu_(product, torch::randn({4}), torch::randn({4, 2, 4})),
               std::exception);
  EXPECT_THROW(
      bias_message_relu_(product, torch::randn({4}, torch::kFloat64), torch::randn({5, 2, 4})),
      std::exception);
}

}  // namespace
}  // namespace smarl::models
