// The message-passing layers against explicit per-node loops, their symmetries and gradients.
#include <gtest/gtest.h>

#include <cmath>

#include "models/attention_aggregation.h"
#include "models/gnn.h"
#include "models/graph_transformer.h"
#include "models/masked_softmax.h"
#include "tests/models/test_graphs.h"

namespace smarl::models {
namespace {

using testing::gradcheck_error;
using testing::random_graph;

const core::GraphShape kSmall{3, 8, 3, 5, 4, 3};  // B, V, N, K, F, E

double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

TEST(MaskedSoftmax, MatchesLoopAndZeroesEmptyRows) {
  torch::manual_seed(1);
  const auto logits = torch::randn({4, 6, 3}, torch::kFloat64) * 5;
  auto mask = torch::rand({4, 6, 1}) < 0.5;
  mask[2].fill_(false);  // an empty receiver
  mask[3].fill_(true);
  const auto weights = masked_softmax(logits, mask, 1);
  ASSERT_FALSE(torch::isnan(weights).any().item<bool>());
  for (int64_t r = 0; r < 4; ++r) {
    for (int64_t h = 0; h < 3; ++h) {
      double max = -INFINITY, sum = 0;
      for (int64_t k = 0; k < 6; ++k) {
        if (mask[r][k][0].item<bool>()) max = std::max(max, logits[r][k][h].item<double>());
      }
      for (int64_t k = 0; k < 6; ++k) {
        if (mask[r][k][0].item<bool>()) sum += std::exp(logits[r][k][h].item<double>() - max);
      }
      for (int64_t k = 0; k < 6; ++k) {
        const double expected =
            mask[r][k][0].item<bool>() ? std::exp(logits[r][k][h].item<double>() - max) / sum : 0.0;
        EXPECT_NEAR(weights[r][k][h].item<double>(), expected, 1e-12) << r << " " << k << " " << h;
      }
    }
  }
  EXPECT_EQ(weights[2].abs().sum().item<double>(), 0.0);
}

// The reference's per-edge formulas, one receiver and one head at a time.
torch::Tensor loop_graph_transformer(GraphTransformerLayerImpl& layer, const torch::Tensor& x,
                                     const core::GraphBatch& g) {
  const int64_t B = x.size(0), V = x.size(1), N = g.num_agents(), K = g.num_slots();
  const int64_t H = layer.heads(), d = layer.out_dim();
  const auto& wq = layer.query->weight;
  const auto& bq = layer.query->bias;
  const auto wk = layer.key_value->weight.narrow(0, 0, H * d);
  const auto bk = layer.key_value->bias.narrow(0, 0, H * d);
  const auto wv = layer.key_value->weight.narrow(0, H * d, H * d);
  const auto bv = layer.key_value->bias.narrow(0, H * d, H * d);
  const auto& we = layer.edge->weight;
  auto out = torch::zeros({B, V, d}, x.options());
  for (int64_t b = 0; b < B; ++b) {
    for (int64_t i = 0; i < V; ++i) {
      auto node = torch::mv(layer.update->weight, x[b][i]) + layer.update->bias;
      if (i < N) {
        const auto q = (torch::mv(wq, x[b][i]) + bq).view({H, d});
        auto message = torch::zeros({d}, x.options());
        for (int64_t h = 0; h < H; ++h) {
          std::vector<double> logits;
          std::vector<torch::Tensor> values;
          for (int64_t k = 0; k < K; ++k) {
            if (!g.mask[b][i][k].item<bool>()) continue;
            const auto s = x[b][g.senders[b][i][k].item<int64_t>()];
            const auto key = (torch::mv(wk, s) + bk).view({H, d})[h];
            const auto value = (torch::mv(wv, s) + bv).view({H, d})[h] +
                               torch::mv(we, g.edges[b][i][k]).view({H, d})[h];
            logits.push_back(torch::dot(q[h], key).item<double>() / std::sqrt(double(d)));
            values.push_back(value);
          }
          double max = -INFINITY, sum = 0;
          for (double l : logits) max = std::max(max, l);
          for (double l : logits) sum += std::exp(l - max);
          for (size_t e = 0; e < logits.size(); ++e) {
            message += values[e] * (std::exp(logits[e] - max) / sum / H);
          }
        }
        node = node + message;
      }
      out[b][i] = torch::relu(node);
    }
  }
  return out;
}

TEST(GraphTransformerLayer, MatchesPerNodeLoop) {
  torch::manual_seed(2);
  GraphTransformerLayer layer(kSmall.node_dim, kSmall.edge_dim, 6, 3);
  layer->to(torch::kFloat64);
  // Non-zero biases, so that a bias applied in the wrong place shows.
  for (auto& p : layer->parameters()) p.data().normal_(0.0, 0.5);
  const auto g = random_graph(kSmall, torch::kFloat64, 0.6, {1});
  const auto out = layer->forward(g.nodes, g);
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{3, 8, 6}));
  EXPECT_LT(max_abs_diff(out, loop_graph_transformer(*layer, g.nodes, g)), 1e-6);
  // The agents-only output is the agent rows of the full one.
  EXPECT_LT(max_abs_diff(layer->forward(g.nodes, g, true), out.narrow(1, 0, 3)), 1e-12);
}

TEST(GraphTransformerLayer, MatchesPerNodeLoopInFloat32) {
  torch::manual_seed(3);
  GraphTransformerLayer layer(7, 4, 64, 3);
  const auto g = random_graph(testing::lidar_spread_shape(4), torch::kFloat32);
  EXPECT_LT(max_abs_diff(layer->forward(g.nodes, g), loop_graph_transformer(*layer, g.nodes, g)),
            1e-5);
}

// Without gradients the layer keeps the products of its weights (the query and value kernels)
// between calls: the same output bit for bit as with gradients, before and after an in-place weight
// update (an optimiser step), which must show in the next output.
TEST(GraphTransformerLayer, KeptWeightProductsFollowEveryWeightUpdate) {
  torch::manual_seed(5);
  GraphTransformerLayer layer(7, 4, 16, 3);
  const auto g = random_graph(testing::lidar_spread_shape(4), torch::kFloat32);
  auto without_grad = [&] {
    torch::NoGradGuard no_grad;
    return layer->forward(g.nodes, g);
  };
  const auto first = without_grad();
  EXPECT_TRUE(torch::equal(first, without_grad()));  // from the kept products
  EXPECT_EQ(layer->no_grad_weight_products(), 1);
  EXPECT_TRUE(torch::equal(first, layer->forward(g.nodes, g).detach()));
  EXPECT_EQ(layer->no_grad_weight_products(), 1);  // with gradients nothing is kept
  for (torch::Tensor* w : {&layer->query->weight, &layer->query->bias, &layer->key_value->weight,
                           &layer->key_value->bias, &layer->edge->weight}) {
    const auto before = without_grad();
    {
      torch::NoGradGuard no_grad;
      w->add_(0.05);  // as an optimiser's step does
    }
    const auto after = without_grad();
    EXPECT_GT(max_abs_diff(after, before), 1e-6);
    EXPECT_TRUE(torch::equal(after, layer->forward(g.nodes, g).detach()));
  }
  EXPECT_EQ(layer->no_grad_weight_products(), 6);  // once more per update
  // New storages (Module::to, torch::load): float64 and back, with no-grad calls in between.
  const auto float32 = without_grad();
  layer->to(torch::kFloat64);
  const auto g64 = random_graph(testing::lidar_spread_shape(4), torch::kFloat64);
  torch::Tensor float64;
  {
    torch::NoGradGuard no_grad;
    float64 = layer->forward(g64.nodes, g64);
  }
  EXPECT_EQ(float64.scalar_type(), torch::kFloat64);
  EXPECT_TRUE(torch::equal(float64, layer->forward(g64.nodes, g64).detach()));
  layer->to(torch::kFloat32);
  EXPECT_TRUE(torch::equal(without_grad(), layer->forward(g.nodes, g).detach()));
  EXPECT_LT(max_abs_diff(without_grad(), float32), 1e-6);  // float32 -> float64 -> float32
}

TEST(GraphTransformerLayer, IsolatedAgentGetsReluOfItsUpdate) {
  torch::manual_seed(4);
  GraphTransformerLayer layer(kSmall.node_dim, kSmall.edge_dim, 5, 2);
  for (auto& p : layer->parameters()) p.data().normal_(0.0, 0.5);
  const auto g = random_graph(kSmall, torch::kFloat32, 1.0, {0, 2});
  const auto out = layer->forward(g.nodes, g);
  ASSERT_FALSE(torch::isnan(out).any().item<bool>());
  for (int64_t agent : {0, 2}) {
    const auto expected = torch::relu(layer->update(g.nodes.select(1, agent)));
    EXPECT_LT(max_abs_diff(out.select(1, agent), expected), 1e-6);
  }
  // A connected agent does receive a message.
  EXPECT_GT(max_abs_diff(out.select(1, 1), torch::relu(layer->update(g.nodes.select(1, 1)))), 1e-3);
  // An isolated agent's gradient is finite too.
  auto x = g.nodes.clone().set_requires_grad(true);
  layer->forward(x, g).sum().backward();
  EXPECT_TRUE(torch::isfinite(x.grad()).all().item<bool>());
}

// Permuting the K slots of every receiver (senders, edges and mask together) changes nothing.
TEST(Gnn, SlotPermutationInvariance) {
  torch::manual_seed(5);
  GnnConfig config;
  for (const std::string layer : {"graph_transformer", "attention_aggregation"}) {
    config.layer = layer;
    Gnn gnn(config, GraphDims{kSmall.node_dim, kSmall.edge_dim});
    gnn->to(torch::kFloat64);
    const auto g = random_graph(kSmall, torch::kFloat64);
    const auto perm = torch::randperm(kSmall.num_slots, torch::kInt64);
    auto p = g;
    p.senders = g.senders.index_select(2, perm);
    p.edges = g.edges.index_select(2, perm);
    p.mask = g.mask.index_select(2, perm);
    EXPECT_LT(max_abs_diff(gnn->forward(g), gnn->forward(p)), 1e-10) << layer;
  }
}

// Relabelling the agents permutes the agent outputs the same way.
TEST(Gnn, AgentPermutationEquivariance) {
  torch::manual_seed(6);
  GnnConfig config;
  for (const std::string layer : {"graph_transformer", "attention_aggregation"}) {
    config.layer = layer;
    Gnn gnn(config, GraphDims{kSmall.node_dim, kSmall.edge_dim});
    gnn->to(torch::kFloat64);
    const auto g = random_graph(kSmall, torch::kFloat64);
    const int64_t V = kSmall.num_nodes;
    const std::vector<int64_t> new_to_old = {2, 0, 1};  // new agent j was agent new_to_old[j]
    auto node_perm = torch::arange(V, torch::kInt64);
    auto old_to_new = torch::arange(V, torch::kInt64);
    for (int64_t j = 0; j < 3; ++j) {
      node_perm[j] = new_to_old[j];
      old_to_new[new_to_old[j]] = j;
    }
    const auto agent_perm = node_perm.narrow(0, 0, 3);
    auto p = g;
    p.nodes = g.nodes.index_select(1, node_perm);
    p.senders = old_to_new.index({g.senders.index_select(1, agent_perm)});
    p.edges = g.edges.index_select(1, agent_perm);
    p.mask = g.mask.index_select(1, agent_perm);
    EXPECT_LT(max_abs_diff(gnn->forward(p), gnn->forward(g).index_select(1, agent_perm)), 1e-10)
        << layer;
  }
}

// The AttentionAggregation layer against the written formulas, receiver by receiver.
TEST(AttentionAggregationLayer, MatchesPerNodeLoop) {
  torch::manual_seed(7);
  AttentionAggregationLayer layer(kSmall.node_dim, kSmall.edge_dim, 6, 5,
                                  AttentionAggregationSizes{{8, 7}, {9}, {8}});
  layer->to(torch::kFloat64);
  const auto g = random_graph(kSmall, torch::kFloat64, 0.6, {2});
  const auto out = layer->forward(g.nodes, g);
  // Rebuild the layer's pieces as named submodules.
  auto children = layer->named_children();
  auto message_mlp = children["message_mlp"]->as<MlpImpl>();
  auto message_out = children["message_out"]->as<torch::nn::LinearImpl>();
  auto attention_mlp = children["attention_mlp"]->as<MlpImpl>();
  auto attention_out = children["attention_out"]->as<torch::nn::LinearImpl>();
  auto update_mlp = children["update_mlp"]->as<MlpImpl>();
  auto update_out = children["update_out"]->as<torch::nn::LinearImpl>();
  for (int64_t b = 0; b < kSmall.num_envs; ++b) {
    for (int64_t i = 0; i < kSmall.num_nodes; ++i) {
      auto aggregated = torch::zeros({6}, torch::kFloat64);
      if (i < kSmall.num_agents) {
        std::vector<torch::Tensor> messages;
        std::vector<double> gates;
        for (int64_t k = 0; k < kSmall.num_slots; ++k) {
          if (!g.mask[b][i][k].item<bool>()) continue;
          const auto s = g.nodes[b][g.senders[b][i][k].item<int64_t>()];
          const auto m = message_out->forward(
              message_mlp->forward(torch::cat({g.edges[b][i][k], s, g.nodes[b][i]})));
          messages.push_back(m);
          gates.push_back(attention_out->forward(attention_mlp->forward(m)).item<double>());
        }
        double max = -INFINITY, sum = 0;
        for (double l : gates) max = std::max(max, l);
        for (double l : gates) sum += std::exp(l - max);
        for (size_t e = 0; e < gates.size(); ++e) {
          aggregated += messages[e] * (std::exp(gates[e] - max) / sum);
        }
      }
      const auto expected =
          update_out->forward(update_mlp->forward(torch::cat({g.nodes[b][i], aggregated})));
      EXPECT_LT(max_abs_diff(out[b][i], expected), 1e-6) << b << " " << i;
    }
  }
}

TEST(GraphTransformerLayer, GradientsMatchFiniteDifferences) {
  torch::manual_seed(8);
  const core::GraphShape tiny{2, 6, 3, 4, 3, 2};
  GraphTransformerLayer layer(tiny.node_dim, tiny.edge_dim, 4, 2);
  layer->to(torch::kFloat64);
  for (auto& p : layer->parameters()) p.data().normal_(0.0, 0.7);
  const auto g = random_graph(tiny, torch::kFloat64, 0.7, {1});
  const auto weights = torch::randn({2, 6, 4}, torch::kFloat64);
  // d/d nodes
  EXPECT_LT(
      gradcheck_error(
          [&](const torch::Tensor& x) { return (layer->forward(x, g) * weights).sum(); }, g.nodes),
      1e-6);
  // d/d nodes through a last layer (agents only), whose update and queries read one narrow view
  const auto agent_weights = weights.narrow(1, 0, 3);
  EXPECT_LT(gradcheck_error(
                [&](const torch::Tensor& x) {
                  return (layer->forward(x, g, /*agents_only=*/true) * agent_weights).sum();
                },
                g.nodes),
            1e-6);
  // d/d edges
  EXPECT_LT(gradcheck_error(
                [&](const torch::Tensor& e) {
                  auto h = g;
                  h.edges = e;
                  return (layer->forward(g.nodes, h) * weights).sum();
                },
                g.edges),
            1e-6);
  // d/d every parameter (the fused k|v kernel included)
  for (const auto& item : layer->named_parameters()) {
    EXPECT_LT(testing::parameter_gradcheck_error(
                  [&] { return (layer->forward(g.nodes, g) * weights).sum(); }, item.value()),
              1e-6)
        << item.key();
  }
}

}  // namespace
}  // namespace smarl::models
