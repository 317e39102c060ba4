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
  const int64_t H = heads_, d = out_dim_, F = input_dim_;
  SMARL_CHECK(x.dim() == 3 && x.size(2) == input_dim_,
              "GraphTransformer expects x [B,V," << input_dim_ << "], got " << x.sizes());
  const auto senders = gather_senders(x, graph.senders);  // [B,N,K,F]
  const auto key_kernel = key_value->weight.narrow(0, 0, H * d).view({H, d, F});
  // q'_h = K_hᵀ q_h, per head one [B·N,d] x [d,F] product: [H,B·N,F], then [B·N,H,F].
  const auto query_inputs =
      torch::bmm(query(x.narrow(1, 0, N)).view({B * N, H, d}).transpose(0, 1), key_kernel)
          .transpose(0, 1);
  // logits [B·N,H,K] = q' x_sᵀ, softmax over the slots (the last axis).
  const auto logits =
      torch::bmm(query_inputs, senders.reshape({B * N, K, F}).transpose(1, 2)).view({B, N, H, K}) *
      (1.0 / std::sqrt(static_cast<double>(d)));
  return {masked_softmax(logits, graph.mask.unsqueeze(2), 3), senders};
}

torch::Tensor GraphTransformerLayerImpl::attention(const torch::Tensor& x,
                                                   const core::GraphBatch& graph) {
  return attend(x, graph).alpha.permute({0, 1, 3, 2}).contiguous();  // [B,N,K,H]
}

torch::Tensor GraphTransformerLayerImpl::forward(const torch::Tensor& x,
                                                 const core::GraphBatch& graph, bool agents_only) {
  const int64_t B = x.size(0), V = x.size(1), N = graph.num_agents(), K = graph.num_slots();
  const int64_t H = heads_, d = out_dim_, F = input_dim_, E = edge_dim_;
  const auto [alpha, senders] = attend(x, graph);
  const auto alpha_t = alpha.view({B * N, H, K});
  // Σ_k α x_s [B·N,H,F], Σ_k α e [B·N,H,E], Σ_k α [B·N,H].
  const auto pooled_inputs = torch::bmm(alpha_t, senders.reshape({B * N, K, F}));
  const auto pooled_edges = torch::bmm(alpha_t, graph.edges.reshape({B * N, K, E}));
  const auto alpha_sum = alpha_t.sum(-1);
  // Per-head kernels as [H·F, d] (value) and [H·E, d] (edge), so that one product sums the heads.
  const auto value_kernel = key_value->weight.narrow(0, H * d, H * d)
                                .view({H, d, F})
                                .permute({0, 2, 1})
                                .reshape({H * F, d});
  const auto edge_kernel = edge->weight.view({H, d, E}).permute({0, 2, 1}).reshape({H * E, d});
  const auto value_bias = key_value->bias.narrow(0, H * d, H * d).view({H, d});
  const auto message = (torch::mm(pooled_inputs.reshape({B * N, H * F}), value_kernel) +
                        torch::mm(pooled_edges.reshape({B * N, H * E}), edge_kernel) +
                        torch::mm(alpha_sum, value_bias))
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
  return s.num_agents * input_dim_ * width                                      // q per agent
         + s.num_agents * width * input_dim_                                    // q' = Kᵀ q
         + slots * heads_ * input_dim_                                          // logits
         + slots * heads_ * (input_dim_ + edge_dim_ + 1)                        // Σ α x, e, 1
         + s.num_agents * heads_ * (input_dim_ + edge_dim_ + 1) * out_dim_      // projections
         + (agents_only ? s.num_agents : s.num_nodes) * input_dim_ * out_dim_;  // update
}

}  // namespace smarl::models
