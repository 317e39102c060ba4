// GRU and LSTM cells against their written equations, their initialisation, and the sequence
// evaluation (plain and chunked) against single steps.
#include <gtest/gtest.h>

#include <cmath>

#include "models/gru_cell.h"
#include "models/lstm_cell.h"
#include "models/rnn.h"
#include "tests/models/test_graphs.h"

namespace smarl::models {
namespace {

using testing::count_parameters;

double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

// Deterministic, non-symmetric values for every parameter.
void set_fixed_weights(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  double phase = 0.3;
  for (auto& p : module.parameters()) {
    const auto n = p.numel();
    p.copy_(torch::sin(torch::arange(n, torch::kFloat64) * 0.7 + phase).view(p.sizes()) * 0.4);
    phase += 1.1;
  }
}

torch::Tensor rows(const torch::Tensor& w, int64_t block, int64_t width) {
  return w.narrow(0, block * width, width);
}

TEST(GruCell, OneStepMatchesEquations) {
  const int64_t in = 3, W = 4;
  GruCell cell(in, W);
  cell->to(torch::kFloat64);
  set_fixed_weights(*cell);
  const auto x = torch::tensor({0.5, -1.0, 2.0}, torch::kFloat64).repeat({2, 1});
  const auto h = torch::tensor({0.1, -0.2, 0.3, 0.9}, torch::kFloat64).repeat({2, 1});
  const auto& wi = cell->input->weight;
  const auto& bi = cell->input->bias;
  const auto& wh = cell->hidden->weight;
  auto dense = [&](const torch::Tensor& w, const torch::Tensor& v) {
    return torch::matmul(v, w.t());
  };
  const auto r =
      torch::sigmoid(dense(rows(wi, 0, W), x) + rows(bi, 0, W) + dense(rows(wh, 0, W), h));
  const auto z =
      torch::sigmoid(dense(rows(wi, 1, W), x) + rows(bi, 1, W) + dense(rows(wh, 1, W), h));
  const auto n = torch::tanh(dense(rows(wi, 2, W), x) + rows(bi, 2, W) +
                             r * (dense(rows(wh, 2, W), h) + cell->hidden_bias_n));
  const auto expected = (1 - z) * n + z * h;
  EXPECT_LT(max_abs_diff(cell->forward(x, h), expected), 1e-12);
}

// A width-1 GRU evaluated by hand (python, math module): the gate order and the place of b_hn.
TEST(GruCell, ScalarHandValue) {
  GruCell cell(1, 1);
  cell->to(torch::kFloat64);
  torch::NoGradGuard no_grad;
  cell->input->weight.copy_(torch::tensor({0.5, -0.3, 0.8}, torch::kFloat64).view({3, 1}));
  cell->input->bias.copy_(torch::tensor({0.1, 0.2, -0.1}, torch::kFloat64));
  cell->hidden->weight.copy_(torch::tensor({0.7, 0.4, -0.6}, torch::kFloat64).view({3, 1}));
  cell->hidden_bias_n.fill_(0.05);
  const auto x = torch::full({1, 1}, 1.5, torch::kFloat64);
  const auto h = torch::full({1, 1}, 0.3, torch::kFloat64);
  EXPECT_NEAR(cell->forward(x, h).item<double>(), 0.5465473014684675, 1e-14);
}

TEST(LstmCell, OneStepMatchesEquations) {
  const int64_t in = 3, W = 4;
  LstmCell cell(in, W);
  cell->to(torch::kFloat64);
  set_fixed_weights(*cell);
  const auto x = torch::tensor({0.5, -1.0, 2.0}, torch::kFloat64).unsqueeze(0);
  const auto c = torch::tensor({0.4, 0.0, -0.7, 1.2}, torch::kFloat64).unsqueeze(0);
  const auto h = torch::tensor({0.1, -0.2, 0.3, 0.9}, torch::kFloat64).unsqueeze(0);
  const auto& wi = cell->input->weight;
  const auto& wh = cell->hidden->weight;
  const auto& bh = cell->hidden->bias;
  auto gate = [&](int64_t g) {
    return torch::matmul(x, rows(wi, g, W).t()) + torch::matmul(h, rows(wh, g, W).t()) +
           rows(bh, g, W);
  };
  const auto i = torch::sigmoid(gate(0)), f = torch::sigmoid(gate(1));
  const auto g = torch::tanh(gate(2)), o = torch::sigmoid(gate(3));
  const auto c_next = f * c + i * g;
  const auto h_next = o * torch::tanh(c_next);
  const auto [c_out, h_out] = cell->forward(x, c, h);
  EXPECT_LT(max_abs_diff(c_out, c_next), 1e-12);
  EXPECT_LT(max_abs_diff(h_out, h_next), 1e-12);
}

TEST(Rnn, ParameterCountsAreFlax) {
  EXPECT_EQ(count_parameters(*GruCell(64, 64)), 24832);
  EXPECT_EQ(count_parameters(*LstmCell(64, 64)), 33024);
}

TEST(Rnn, InitialisationIsLecunNormalAndOrthogonal) {
  torch::manual_seed(11);
  GruCell cell(256, 64);
  const auto w = cell->input->weight;  // [192, 256]
  const double std = 1.0 / 16.0;
  EXPECT_NEAR(w.std().item<double>(), std, 0.03 * std);
  EXPECT_LE(w.abs().max().item<double>(), 2.0 * std / 0.87962566103423978 + 1e-6);
  for (int64_t gate = 0; gate < 3; ++gate) {
    const auto block = rows(cell->hidden->weight, gate, 64);
    EXPECT_LT(max_abs_diff(torch::matmul(block.t(), block), torch::eye(64)), 1e-5);
  }
  EXPECT_EQ(cell->input->bias.abs().sum().item<double>(), 0.0);
  EXPECT_EQ(cell->hidden_bias_n.abs().sum().item<double>(), 0.0);
}

class RnnSequence : public ::testing::TestWithParam<std::string> {};

TEST_P(RnnSequence, ScanEqualsSingleSteps) {
  torch::manual_seed(12);
  RnnConfig config;
  config.cell = GetParam();
  config.layers = 2;
  const int64_t W = 8, T = 16, B = 2, N = 3;
  Rnn rnn(config, W);
  rnn->to(torch::kFloat64);
  const auto x = torch::randn({T, B, N, W}, torch::kFloat64);
  const auto start = torch::randn({B, N, 2, config.carries(), W}, torch::kFloat64);
  auto state = start;
  std::vector<torch::Tensor> outputs;
  for (int64_t t = 0; t < T; ++t) {
    auto out = rnn->step(x[t], state);
    outputs.push_back(out.output);
    state = out.state;
  }
  const auto scanned = rnn->scan(x, start);
  ASSERT_EQ(scanned.output.sizes(), x.sizes());
  EXPECT_LT(max_abs_diff(scanned.output, torch::stack(outputs)), 1e-12);
  EXPECT_LT(max_abs_diff(scanned.state, state), 1e-12);
}

TEST_P(RnnSequence, ChunkedScanRestartsFromZeroEveryChunk) {
  torch::manual_seed(13);
  RnnConfig config;
  config.cell = GetParam();
  const int64_t W = 8, T = 48, chunk = 16, B = 2, N = 3;
  Rnn rnn(config, W);
  rnn->to(torch::kFloat64);
  const auto x = torch::randn({T, B, N, W}, torch::kFloat64);
  const auto start = torch::randn({B, N, 1, config.carries(), W}, torch::kFloat64);
  auto state = start;
  std::vector<torch::Tensor> outputs;
  for (int64_t t = 0; t < T; ++t) {
    if (t > 0 && t % chunk == 0) state = torch::zeros_like(state);
    auto out = rnn->step(x[t], state);
    outputs.push_back(out.output);
    state = out.state;
  }
  const auto chunked = rnn->scan(x, start, chunk);
  EXPECT_LT(max_abs_diff(chunked.output, torch::stack(outputs)), 1e-12);
  EXPECT_LT(max_abs_diff(chunked.state, state), 1e-12);
  // Without chunks the later steps differ: the reset is real.
  EXPECT_GT(max_abs_diff(rnn->scan(x, start).output[chunk], chunked.output[chunk]), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Cells, RnnSequence, ::testing::Values("gru", "lstm"));

}  // namespace
}  // namespace smarl::models
