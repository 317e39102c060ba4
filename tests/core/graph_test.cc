#include "core/graph.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/errors.h"

namespace smarl::core {
namespace {

using ::testing::HasSubstr;

GraphBatch valid_graph() {
  GraphShape shape{2, 5, 2, 3, 4, 2};
  GraphBatch g = GraphBatch::zeros(shape);
  g.node_type.narrow(1, 0, 2).fill_(static_cast<int64_t>(NodeType::kAgent));
  g.node_type.narrow(1, 2, 3).fill_(static_cast<int64_t>(NodeType::kGoal));
  g.senders.fill_(4);
  g.mask.fill_(true);
  return g;
}

void expect_invalid(const GraphBatch& g, const std::string& fragment) {
  EXPECT_THAT([&] { g.validate(); }, ::testing::ThrowsMessage<InternalError>(HasSubstr(fragment)));
}

TEST(GraphBatch, ZerosHasTheRequestedShapes) {
  const GraphBatch g = GraphBatch::zeros({3, 7, 2, 5, 6, 4});
  EXPECT_EQ(g.nodes.sizes(), (std::vector<int64_t>{3, 7, 6}));
  EXPECT_EQ(g.node_type.sizes(), (std::vector<int64_t>{3, 7}));
  EXPECT_EQ(g.senders.sizes(), (std::vector<int64_t>{3, 2, 5}));
  EXPECT_EQ(g.edges.sizes(), (std::vector<int64_t>{3, 2, 5, 4}));
  EXPECT_EQ(g.mask.sizes(), (std::vector<int64_t>{3, 2, 5}));
  EXPECT_FALSE(g.mask.any().item<bool>());
  const GraphShape s = g.shape();
  EXPECT_EQ(s.num_envs, 3);
  EXPECT_EQ(s.num_nodes, 7);
  EXPECT_EQ(s.num_agents, 2);
  EXPECT_EQ(s.num_slots, 5);
  EXPECT_EQ(s.node_dim, 6);
  EXPECT_EQ(s.edge_dim, 4);
}

TEST(GraphBatch, ValidGraphPasses) { EXPECT_NO_THROW(valid_graph().validate()); }

TEST(GraphBatch, ValidateCatchesEachKindOfMistake) {
  {
    auto g = valid_graph();
    g.senders[1][0][2] = 5;  // V = 5
    expect_invalid(g, "senders must index [0, 5)");
  }
  {
    auto g = valid_graph();
    g.senders[0][1][0] = -1;
    expect_invalid(g, "senders must index");
  }
  {
    auto g = valid_graph();
    g.node_type[1][1] = static_cast<int64_t>(NodeType::kGoal);
    expect_invalid(g, "first N=2 nodes must be agents");
  }
  {
    auto g = valid_graph();
    g.nodes = g.nodes.to(torch::kFloat64);
    expect_invalid(g, "nodes must be float32");
  }
  {
    auto g = valid_graph();
    g.mask = g.mask.to(torch::kInt64);
    expect_invalid(g, "mask must be bool");
  }
  {
    auto g = valid_graph();
    g.edges = torch::zeros({2, 2, 4, 2});
    expect_invalid(g, "does not match senders");
  }
  {
    auto g = valid_graph();
    g.node_type = torch::zeros({2, 6}, torch::kInt64);
    expect_invalid(g, "does not match nodes");
  }
  {
    auto g = valid_graph();
    g.nodes[0][3][1] = std::numeric_limits<float>::quiet_NaN();
    expect_invalid(g, "non-finite");
  }
  {
    auto g = valid_graph();
    g.senders = g.senders.unsqueeze(0);
    expect_invalid(g, "senders must be [B,N,K]");
  }
}

TEST(GraphBatch, SliceAndCloneKeepValues) {
  auto g = valid_graph();
  g.nodes.copy_(torch::arange(2 * 5 * 4, torch::kFloat32).reshape({2, 5, 4}));
  const auto slice = g.slice_envs(1, 2);
  EXPECT_EQ(slice.num_envs(), 1);
  EXPECT_EQ(slice.nodes[0][0][0].item<float>(), 20.0f);
  auto copy = g.clone();
  copy.nodes.zero_();
  EXPECT_EQ(g.nodes[1][0][0].item<float>(), 20.0f);
}

}  // namespace
}  // namespace smarl::core
