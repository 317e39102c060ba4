#include "models/graph_transformer.h"

#include <cmath>

#include "core/errors.h"
#include "models/init.h"
#include "models/masked_softmax.h"

namespace smarl::models {

torch::Tensor gather_senders(const torch::Tensor& x, const torch::Tensor& senders) {
  const int64_t B = x.size(0), V = x.size(1), F = x.size(2);
  const int64_t N = senders.size(1), K = senders.size(2);
  const auto offsets = torch::arange(B, senders.options()).mul_(V).view({B, 1, 1});
  const auto rows = (senders + offsets).view({-1});
  return x.reshape({B * V, F}).index_select(0, rows).view({B, N, K, F});
}

GraphTransformerLayerImpl::GraphTransformerLayerImpl(int64_t input_dim, int64_t edge_dim,
                                                     int64_t out_dim, int64_t heads)
    : input_dim_(input_dim), edge_dim_(edge_dim), out_dim_(out_dim), heads_(heads) {
  SMARL_CHECK(input_dim > 0 && edge_dim > 0 && out_dim > 0 && heads > 0,
              "bad GraphTransformer sizes " << input_dim << ", " << edge_dim << ", " << out_dim
                                            << ", " << heads);
  const int64_t width = heads * out_dim;
  query = register_module("query", torch::nn::Linear(input_dim, width));
  key_value = register_module("key_value", torch::nn::Linear(input_dim, 2 * width));
  edge = register_module("edge",
                         torch::nn::Linear(torch::nn::LinearOptions(edge_dim, width).bias(false)));
  update = register_module("update", torch::nn::Linear(input_dim, out_dim));
  init_orthogonal(query);
  init_orthogonal(edge);
  init_orthogonal(update);
  init_orthogonal_rows(key_value->weight, 0, width);
  init_orthogonal_rows(key_value->weight, width, width);
  torch::NoGradGuard no_grad;
  key_value->bias.zero_();
}

GraphTransformerLayerImpl::Attention GraphTransformerLayerImpl::attend(
    const torch::Tensor& x, const core::GraphBatch& graph) {
  const int64_t B = x.size(0), N = graph.num_agents(), K = graph.num_slots();
  const int64_t H = heads_, d = out_dim_;
  SMARL_CHECK(x.dim() == 3 && x.size(2) == input_dim_,
              "GraphTransformer expects x [B,V," << input_dim_ << "], got " << x.sizes());
  const auto kv = gather_senders(key_value(x), graph.senders).view({B, N, K, 2, H, d});
  const auto keys = kv.select(3, 0);                                              // [B,N,K,H,d]
  const auto values = kv.select(3, 1) + edge(graph.edges).view({B, N, K, H, d});  // [B,N,K,H,d]
  const auto queries = query(x.narrow(1, 0, N)).view({B, N, 1, H, d});
  const auto logits = (queries * keys).sum(-1) * (1.0 / std::sqrt(static_cast<double>(d)));
  return {masked_softmax(logits, graph.mask.unsqueeze(-1), 2), values};
}

torch::Tensor GraphTransformerLayerImpl::attention(const torch::Tensor& x,
                                                   const core::GraphBatch& graph) {
  return attend(x, graph).alpha;
}

torch::Tensor GraphTransformerLayerImpl::forward(const torch::Tensor& x,
                                                 const core::GraphBatch& graph, bool agents_only) {
  const int64_t B = x.size(0), V = x.size(1), N = graph.num_agents(), K = graph.num_slots();
  const int64_t H = heads_, d = out_dim_;
  const auto [alpha, values] = attend(x, graph);
  // Σ_h Σ_k α_{k,h} value_{k,h} as one batched [1, K·H] x [K·H, d] product per agent.
  const auto message =
      torch::bmm(alpha.reshape({B * N, 1, K * H}), values.reshape({B * N, K * H, d}))
          .view({B, N, d}) *
      (1.0 / static_cast<double>(H));
  if (agents_only) return torch::relu(update(x.narrow(1, 0, N)) + message);
  // Only the first N rows receive a message: pad it with zero rows for the other V-N nodes.
  const auto padded = torch::constant_pad_nd(message, {0, 0, 0, V - N});
  return torch::relu(update(x) + padded);
}

int64_t GraphTransformerLayerImpl::macs(const core::GraphShape& s, bool agents_only) const {
  const int64_t width = heads_ * out_dim_;
  const int64_t slots = s.num_agents * s.num_slots;
  return s.num_nodes * input_dim_ * 2 * width                                   // k|v per node
         + s.num_agents * input_dim_ * width                                    // q per agent
         + slots * edge_dim_ * width                                            // edge projection
         + slots * width                                                        // logits
         + slots * width                                                        // α · value
         + (agents_only ? s.num_agents : s.num_nodes) * input_dim_ * out_dim_;  // update
}

}  // namespace smarl::models
