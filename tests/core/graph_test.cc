#include "core/graph.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/errors.h"
#include "core/graph_reflection.h"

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

// The LiDAR double integrators' rotation about (0.75, 0.75) on one agent row, one goal row and two
// edges, by hand.
TEST(GraphReflection, PointRotationByHand) {
  const auto r = GraphReflection::point_about(0.75f, 2, 7, 4, 2);
  EXPECT_EQ(r.node_scale, (std::vector<float>{-1, -1, -1, -1, 1, 1, 1}));
  EXPECT_EQ(r.node_offset, (std::vector<float>{1.5f, 1.5f, 0, 0, 0, 0, 0}));
  EXPECT_NO_THROW(r.check(7, 4, 2));
  GraphBatch g = GraphBatch::zeros(GraphShape{1, 2, 1, 2, 7, 4});
  g.nodes = torch::tensor({0.2f, 1.0f, 0.3f, -0.1f, 0.0f, 0.0f, 1.0f,  //
                           1.4f, 0.5f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f})
                .view({1, 2, 7});
  g.edges = torch::tensor({-1.2f, 0.5f, 0.3f, -0.1f, 0.05f, 0.0f, 0.0f, 0.0f}).view({1, 1, 2, 4});
  const auto m = r.apply(g);
  const auto expected_nodes = torch::tensor({1.3f, 0.5f, -0.3f, 0.1f, 0.0f, 0.0f, 1.0f,  //
                                             0.1f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f})
                                  .view({1, 2, 7});
  EXPECT_TRUE(torch::allclose(m.nodes, expected_nodes, 0, 1e-6));
  EXPECT_TRUE(torch::equal(m.edges, -g.edges));
  EXPECT_TRUE(torch::equal(m.senders, g.senders));
  EXPECT_TRUE(torch::equal(m.mask, g.mask));
  EXPECT_TRUE(torch::allclose(r.apply(m).nodes, g.nodes, 0, 1e-6));  // an involution
  EXPECT_TRUE(torch::equal(r.apply_to_action(torch::tensor({0.5f, -0.25f})),
                           torch::tensor({-0.5f, 0.25f})));
}

TEST(GraphReflection, CheckRefusesWrongSizesAndMapsThatAreNoInvolution) {
  const auto r = GraphReflection::point_about(0.75f, 2, 7, 4, 2);
  EXPECT_THROW(r.check(8, 4, 2), InternalError);
  EXPECT_THROW(r.check(7, 3, 2), InternalError);
  EXPECT_THROW(r.check(7, 4, 3), InternalError);
  auto scaled = r;
  scaled.edge_scale[1] = 2.0f;
  EXPECT_THROW(scaled.check(7, 4, 2), InternalError);
  auto shifted = r;
  shifted.node_offset[4] = 0.5f;  // a kept column moved: applying it twice moves it twice
  EXPECT_THROW(shifted.check(7, 4, 2), InternalError);
  EXPECT_THROW(GraphReflection::point_about(0.75f, 6, 7, 4, 2), InternalError);
  EXPECT_THROW(r.apply(GraphBatch::zeros(GraphShape{1, 2, 1, 2, 6, 4})), InternalError);
}

}  // namespace
}  // namespace smarl::core
