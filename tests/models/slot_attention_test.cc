// The fused slot attention against a hand-computed case, the unfused LibTorch form and finite
// differences.
#include <gtest/gtest.h>

#include <cmath>

#include "models/gather_rows.h"
#include "models/graph_transformer.h"
#include "models/slot_attention.h"
#include "tests/models/test_graphs.h"
#include "tests/testing/same_bits.h"

namespace smarl::models {
namespace {

using smarl::testing::same_bits;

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

// B graphs of V nodes, N receivers with K slots each; senders drawn with repeats (several agents
// read one node, one agent reads a node twice) and graph 1's receiver 0 with no real slot.
struct GraphInputs {
  torch::Tensor q, nodes, senders, e, mask;
};
GraphInputs random_graph_inputs(int64_t B, int64_t V, int64_t N, int64_t K, int64_t F, int64_t H,
                                torch::Dtype dtype) {
  const auto options = torch::TensorOptions().dtype(dtype);
  GraphInputs in{torch::randn({B * N, H, F}, options), torch::randn({B, V, F}, options),
                 torch::randint(0, V, {B, N, K}, torch::kInt64),
                 torch::randn({B, N, K, 4}, options), torch::rand({B, N, K}) < 0.7};
  in.senders[0][0][1] = in.senders[0][0][0];
  in.mask[0][0].fill_(true);
  in.mask[1][0].fill_(false);
  return in;
}

// Reading the senders' rows in place equals gathering them first (gather_senders +
// slot_attention, the layer's former path) to the bit, outputs and every gradient, on one and two
// threads (B = 150 graphs of N = 3: chunks of whole graphs), for both compiled widths and a
// run-time one.
TEST(SlotAttention, InPlaceSlotRowsEqualGatheredRowsBitwise) {
  const int threads_before = torch::get_num_threads();
  for (const int64_t F : {7, 32, 13}) {
    SCOPED_TRACE("F " + std::to_string(F));
    torch::manual_seed(21);
    const int64_t B = 150, V = 9, N = 3, K = 6, H = 3;
    const GraphInputs in = random_graph_inputs(B, V, N, K, F, H, torch::kFloat32);
    const auto weights = torch::randn({B * N, H, F + 4 + 1});
    std::vector<torch::Tensor> results[3];
    for (int variant = 0; variant < 3; ++variant) {
      torch::set_num_threads(variant == 2 ? 2 : 1);
      auto q = in.q.clone().requires_grad_(true), nodes = in.nodes.clone().requires_grad_(true),
           e = in.e.clone().requires_grad_(true);
      const auto out =
          variant == 0 ? slot_attention(q, gather_senders(nodes, in.senders).view({B * N, K, F}),
                                        e.view({B * N, K, 4}), in.mask.view({B * N, K}))
                       : graph_slot_attention(q, nodes, in.senders, e, in.mask);
      (out.pooled * weights).sum().backward();
      results[variant] = {out.pooled.detach(), out.alpha, q.grad(), nodes.grad(), e.grad()};
    }
    for (int variant = 1; variant < 3; ++variant) {
      for (size_t i = 0; i < results[0].size(); ++i) {
        EXPECT_TRUE(torch::equal(results[0][i], results[variant][i])) << variant << " " << i;
      }
    }
    // A node no slot reads gets no gradient; graph 1's receiver 0 pools nothing.
    const auto read = torch::zeros({B, V}, torch::kBool);
    for (int64_t b = 0; b < B; ++b) {
      for (int64_t i = 0; i < N; ++i) {
        for (int64_t k = 0; k < K; ++k) {
          if (in.mask[b][i][k].item<bool>()) read[b][in.senders[b][i][k].item<int64_t>()] = true;
        }
      }
    }
    const auto unread_grad = results[1][3].index({read.logical_not()});
    EXPECT_EQ(unread_grad.abs().sum().item<double>(), 0.0);
    EXPECT_GT(results[1][3].index({read}).abs().sum().item<double>(), 0.0);
    EXPECT_EQ(results[1][0][N].abs().sum().item<double>(), 0.0);
  }
  torch::set_num_threads(threads_before);
}

// The four compiled forms of the loops (the baseline and the AVX2 copy, heads one at a time and
// in vector lanes) give the same bits, outputs and every gradient: for the widths the
// heads-in-lanes form takes (F = 7, E = 4, float) with 1 to 4 heads and one beyond its lanes (5),
// the two other compiled widths and a run-time one, and double.
TEST(SlotAttention, EveryCompiledCopyOfTheLoopsGivesTheSameBits) {
  const SlotAttentionLoops default_loops = slot_attention_loops();
  EXPECT_EQ(default_loops.avx2, slot_attention_avx2_available());
  EXPECT_TRUE(default_loops.heads_in_lanes);
  EXPECT_TRUE(default_loops.rows_in_registers);
  struct Case {
    int64_t F, H;
    torch::Dtype dtype;
  };
  const Case cases[] = {{7, 1, torch::kFloat32},  {7, 2, torch::kFloat32}, {7, 3, torch::kFloat32},
                        {7, 4, torch::kFloat32},  {7, 5, torch::kFloat32}, {32, 3, torch::kFloat32},
                        {13, 3, torch::kFloat32}, {7, 3, torch::kFloat64}};
  std::vector<SlotAttentionLoops> choices;
  for (const bool avx2 : {false, true}) {
    if (avx2 && !slot_attention_avx2_available()) continue;
    for (const bool lanes : {false, true}) {
      for (const bool registers : {false, true}) choices.push_back({avx2, lanes, registers});
    }
  }
  for (const Case& c : cases) {
    SCOPED_TRACE("F " + std::to_string(c.F) + ", H " + std::to_string(c.H));
    torch::manual_seed(31);
    const int64_t B = 40, V = 9, N = 3, K = 6;
    const GraphInputs in = random_graph_inputs(B, V, N, K, c.F, c.H, c.dtype);
    const auto weights =
        torch::randn({B * N, c.H, c.F + 4 + 1}, torch::TensorOptions().dtype(c.dtype));
    std::vector<std::vector<torch::Tensor>> results;
    for (const SlotAttentionLoops& choice : choices) {
      set_slot_attention_loops(choice);
      auto q = in.q.clone().requires_grad_(true), nodes = in.nodes.clone().requires_grad_(true),
           e = in.e.clone().requires_grad_(true);
      const auto out = graph_slot_attention(q, nodes, in.senders, e, in.mask);
      (out.pooled * weights).sum().backward();
      results.push_back({out.pooled.detach(), out.alpha, q.grad(), nodes.grad(), e.grad()});
    }
    set_slot_attention_loops(default_loops);
    for (size_t v = 1; v < results.size(); ++v) {
      for (size_t i = 0; i < results[0].size(); ++i) {
        EXPECT_TRUE(same_bits(results[0][i], results[v][i])) << "choice " << v << ", output " << i;
      }
    }
    // The heads-in-lanes form against the unfused LibTorch ops, not only against itself.
    const auto slots = gather_senders(in.nodes, in.senders).view({B * N, K, c.F});
    const auto unfused =
        slot_attention_unfused(in.q, slots, in.e.view({B * N, K, 4}), in.mask.view({B * N, K}));
    EXPECT_LT(max_abs_diff(results.back()[0], unfused.pooled), 2e-5);
    EXPECT_LT(max_abs_diff(results.back()[1], unfused.alpha), 2e-5);
  }
}

TEST(SlotAttention, InPlaceSlotRowsGradientsMatchFiniteDifferences) {
  torch::manual_seed(13);
  const GraphInputs in = random_graph_inputs(3, 5, 2, 4, 3, 2, torch::kFloat64);
  const auto weights = torch::randn({6, 2, 3 + 4 + 1}, torch::kFloat64);
  const auto loss = [&](const torch::Tensor& q, const torch::Tensor& nodes) {
    return (graph_slot_attention(q, nodes, in.senders, in.e, in.mask).pooled * weights).sum();
  };
  using testing::gradcheck_error;
  EXPECT_LT(gradcheck_error([&](const torch::Tensor& n) { return loss(in.q, n); }, in.nodes), 1e-7);
  EXPECT_LT(gradcheck_error([&](const torch::Tensor& q) { return loss(q, in.nodes); }, in.q), 1e-7);
}

TEST(SlotAttention, InPlaceSlotRowsRejectBadInputs) {
  const GraphInputs in = random_graph_inputs(2, 5, 2, 3, 7, 2, torch::kFloat32);
  auto outside = in.senders.clone();
  outside[1][1][2] = 5;  // V = 5 rows: 5 is one past the last
  EXPECT_THROW(graph_slot_attention(in.q, in.nodes, outside, in.e, in.mask), std::exception);
  outside[1][1][2] = -1;
  EXPECT_THROW(graph_slot_attention(in.q, in.nodes, outside, in.e, in.mask), std::exception);
  EXPECT_THROW(graph_slot_attention(in.q, in.nodes, in.senders.to(torch::kInt32), in.e, in.mask),
               std::exception);
  EXPECT_THROW(graph_slot_attention(in.q.narrow(0, 0, 3), in.nodes, in.senders, in.e, in.mask),
               std::exception);
  EXPECT_THROW(graph_slot_attention(in.q, in.nodes.narrow(2, 0, 6), in.senders, in.e, in.mask),
               std::exception);
}

TEST(SlotAttention, RejectsMismatchedInputs) {
  const Inputs in = random_inputs(3, 2, 4, 3, 2, torch::kFloat32);
  EXPECT_THROW(slot_attention(in.q, in.x.narrow(1, 0, 3), in.e, in.mask), std::exception);
  EXPECT_THROW(slot_attention(in.q, in.x, in.e, in.mask.to(torch::kFloat32)), std::exception);
  EXPECT_THROW(slot_attention(in.q.to(torch::kFloat64), in.x, in.e, in.mask), std::exception);
}

}  // namespace
}  // namespace smarl::models
