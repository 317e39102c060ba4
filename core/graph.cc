#include "core/graph.h"

#include "core/errors.h"

namespace smarl::core {

GraphBatch GraphBatch::zeros(const GraphShape& s) {
  const auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  const auto i64 = torch::TensorOptions().dtype(torch::kInt64);
  GraphBatch g;
  g.nodes = torch::zeros({s.num_envs, s.num_nodes, s.node_dim}, f32);
  g.node_type = torch::full({s.num_envs, s.num_nodes}, static_cast<int64_t>(NodeType::kPad), i64);
  g.senders = torch::zeros({s.num_envs, s.num_agents, s.num_slots}, i64);
  g.edges = torch::zeros({s.num_envs, s.num_agents, s.num_slots, s.edge_dim}, f32);
  g.mask = torch::zeros({s.num_envs, s.num_agents, s.num_slots}, torch::kBool);
  return g;
}

GraphShape GraphBatch::shape() const {
  return GraphShape{nodes.size(0), nodes.size(1), senders.size(1),
                    senders.size(2), nodes.size(2), edges.size(3)};
}

void GraphBatch::validate() const {
  SMARL_CHECK(nodes.defined() && node_type.defined() && senders.defined() && edges.defined() &&
                  mask.defined(),
              "GraphBatch has an undefined tensor");
  SMARL_CHECK(nodes.dim() == 3, "nodes must be [B,V,F], got " << nodes.sizes());
  SMARL_CHECK(node_type.dim() == 2, "node_type must be [B,V], got " << node_type.sizes());
  SMARL_CHECK(senders.dim() == 3, "senders must be [B,N,K], got " << senders.sizes());
  SMARL_CHECK(edges.dim() == 4, "edges must be [B,N,K,E], got " << edges.sizes());
  SMARL_CHECK(mask.dim() == 3, "mask must be [B,N,K], got " << mask.sizes());
  SMARL_CHECK(nodes.scalar_type() == torch::kFloat32, "nodes must be float32");
  SMARL_CHECK(edges.scalar_type() == torch::kFloat32, "edges must be float32");
  SMARL_CHECK(node_type.scalar_type() == torch::kInt64, "node_type must be int64");
  SMARL_CHECK(senders.scalar_type() == torch::kInt64, "senders must be int64");
  SMARL_CHECK(mask.scalar_type() == torch::kBool, "mask must be bool");
  const auto device = nodes.device();
  for (const auto* t : {&node_type, &senders, &edges, &mask}) {
    SMARL_CHECK(t->device() == device, "GraphBatch tensors live on different devices");
  }
  const int64_t B = nodes.size(0), V = nodes.size(1);
  const int64_t N = senders.size(1), K = senders.size(2);
  SMARL_CHECK(node_type.size(0) == B && node_type.size(1) == V,
              "node_type " << node_type.sizes() << " does not match nodes " << nodes.sizes());
  SMARL_CHECK(senders.size(0) == B, "senders has B=" << senders.size(0) << ", nodes B=" << B);
  SMARL_CHECK(edges.size(0) == B && edges.size(1) == N && edges.size(2) == K,
              "edges " << edges.sizes() << " does not match senders " << senders.sizes());
  SMARL_CHECK(mask.sizes() == senders.sizes(),
              "mask " << mask.sizes() << " does not match senders " << senders.sizes());
  SMARL_CHECK(N >= 1 && N <= V, "num_agents N=" << N << " must be in [1, V=" << V << "]");
  if (B == 0) return;
  if (K > 0) {
    SMARL_CHECK(senders.min().item<int64_t>() >= 0 && senders.max().item<int64_t>() < V,
                "senders must index [0, " << V << ")");
  }
  SMARL_CHECK(
      node_type.narrow(1, 0, N).eq(static_cast<int64_t>(NodeType::kAgent)).all().item<bool>(),
      "the first N=" << N << " nodes must be agents");
  SMARL_CHECK(torch::isfinite(nodes).all().item<bool>(), "nodes hold non-finite values");
  SMARL_CHECK(torch::isfinite(edges).all().item<bool>(), "edges hold non-finite values");
}

GraphBatch GraphBatch::to(const torch::Device& device) const {
  return GraphBatch{nodes.to(device), node_type.to(device), senders.to(device), edges.to(device),
                    mask.to(device)};
}

GraphBatch GraphBatch::slice_envs(int64_t begin, int64_t end) const {
  return GraphBatch{nodes.slice(0, begin, end), node_type.slice(0, begin, end),
                    senders.slice(0, begin, end), edges.slice(0, begin, end),
                    mask.slice(0, begin, end)};
}

GraphBatch GraphBatch::clone() const {
  return GraphBatch{nodes.clone(), node_type.clone(), senders.clone(), edges.clone(),
                    mask.clone()};
}

}  // namespace smarl::core
