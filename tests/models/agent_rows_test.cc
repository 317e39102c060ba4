// split_agent_rows: x's gradient as autograd gives it through a narrow view and x itself, bit for
// bit (−0 included), when either read gets no gradient, and no node without gradients.
#include <gtest/gtest.h>

#include <cmath>

#include "models/agent_rows.h"
#include "tests/testing/same_bits.h"

namespace smarl::models {
namespace {

using smarl::testing::same_bits;

// x's gradient through the two reads, fused or as views, for the given upstream gradients (an
// undefined one: that read's output is not used).
torch::Tensor gradient_of_x(bool fused, const torch::Tensor& x0, int64_t N,
                            const torch::Tensor& grad_agents, const torch::Tensor& grad_table) {
  auto leaf = x0.clone().requires_grad_(true);
  const auto y = leaf * 1.0;  // a non-leaf, as a layer's output
  const AgentRows rows = fused ? split_agent_rows(y, N) : AgentRows{y.narrow(1, 0, N), y};
  std::vector<torch::Tensor> outputs, grads;
  if (grad_agents.defined()) {
    outputs.push_back(rows.agents);
    grads.push_back(grad_agents);
  }
  if (grad_table.defined()) {
    outputs.push_back(rows.table);
    grads.push_back(grad_table);
  }
  return torch::autograd::grad(outputs, {y}, grads)[0];
}

TEST(AgentRows, GradientEqualsTheViewsBitwise) {
  torch::manual_seed(3);
  const int64_t B = 70, V = 9, N = 3, F = 5;
  for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const auto options = torch::TensorOptions().dtype(dtype);
    const auto x0 = torch::randn({B, V, F}, options);
    const auto grad_agents = torch::randn({B, N, F}, options);
    auto grad_table = torch::randn({B, V, F}, options);
    // −0 in the table's gradient on an agent row and on another row: 0 + (−0) is +0.
    grad_table[0][1][2] = -0.0;
    grad_table[0][5][3] = -0.0;
    grad_table[1][0][0] = -0.0;
    const auto fused = gradient_of_x(true, x0, N, grad_agents, grad_table);
    const auto views = gradient_of_x(false, x0, N, grad_agents, grad_table);
    EXPECT_TRUE(same_bits(fused, views));
    // Worked out by hand: the agents' rows are the sum, the others the table's gradient, +0 for −0.
    EXPECT_EQ(fused[3][1][2].item<double>(),
              (grad_agents[3][1][2] + grad_table[3][1][2]).item<double>());
    EXPECT_EQ(fused[3][7][4].item<double>(), grad_table[3][7][4].item<double>());
    EXPECT_FALSE(std::signbit(fused[0][5][3].item<double>()));
    EXPECT_EQ(fused[0][1][2].item<double>(), grad_agents[0][1][2].item<double>());
    EXPECT_EQ(std::signbit(views[0][5][3].item<double>()),
              std::signbit(fused[0][5][3].item<double>()));
  }
}

TEST(AgentRows, OneReadWithoutGradient) {
  torch::manual_seed(4);
  const int64_t B = 4, V = 6, N = 2, F = 3;
  const auto x0 = torch::randn({B, V, F});
  const auto grad_agents = torch::randn({B, N, F});
  auto grad_table = torch::randn({B, V, F});
  grad_table[0][4][1] = -0.0;  // kept as −0 when nothing is added to it
  EXPECT_TRUE(same_bits(gradient_of_x(true, x0, N, grad_agents, {}),
                        gradient_of_x(false, x0, N, grad_agents, {})));
  const auto table_only = gradient_of_x(true, x0, N, {}, grad_table);
  EXPECT_TRUE(same_bits(table_only, gradient_of_x(false, x0, N, {}, grad_table)));
  EXPECT_TRUE(std::signbit(table_only[0][4][1].item<float>()));
}

TEST(AgentRows, ViewsWithoutGradientsAndBadInput) {
  const auto x = torch::randn({2, 5, 3});
  const AgentRows rows = split_agent_rows(x, 2);
  EXPECT_FALSE(rows.agents.requires_grad());
  EXPECT_TRUE(rows.table.is_same(x));
  EXPECT_TRUE(torch::equal(rows.agents, x.narrow(1, 0, 2)));
  EXPECT_THROW(split_agent_rows(x, 6), std::exception);
  EXPECT_THROW(split_agent_rows(x.view({10, 3}), 1), std::exception);
}

}  // namespace
}  // namespace smarl::models
