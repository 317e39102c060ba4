#include "models/graph_transformer.h"

#include <cmath>

#include "core/errors.h"
#include "models/agent_rows.h"
#include "models/bias_message_relu.h"
#include "models/gather_rows.h"
#include "models/init.h"
#include "models/slot_attention.h"

namespace smarl::models {

torch::Tensor gather_senders(const torch::Tensor& x, const torch::Tensor& senders) {
  const int64_t B = x.size(0), V = x.size(1), F = x.size(2);
  const int64_t N = senders.size(1), K = senders.size(2);
  const auto offsets = torch::arange(B, senders.options()).mul_(V).view({B, 1, 1});
  const auto rows = (senders + offsets).view({-1});
  return gather_rows(x.reshape({B * V, F}), rows).view({B, N, K, F});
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

GraphTransformerLayerImpl::WeightProducts GraphTransformerLayerImpl::compute_weight_products()
    const {
  const int64_t H = heads_, d = out_dim_, F = input_dim_, E = edge_dim_;
  // q'_h = K_hᵀ q_h / sqrt(d) = x_i M_h + c_h with M_h = W_q,hᵀ K_h / sqrt(d) [F,F] and
  // c_h = K_hᵀ b_q,h / sqrt(d): the query and key kernels are multiplied first (H products of
  // [F,d] x [d,F], whatever the batch), then one [B·N,F] x [F,H·F] product gives every head's q'.
  // Against q = W_q x + b_q and then H products of [B·N,d] x [d,F]: F·H·F instead of
  // F·H·d + H·d·F multiply-adds per agent (4x fewer in both layers) and no head transpose.
  const double scale = 1.0 / std::sqrt(static_cast<double>(d));
  const auto key_kernel = key_value->weight.narrow(0, 0, H * d).view({H, d, F});
  const auto query_kernel = query->weight.view({H, d, F}).transpose(1, 2);            // [H,F,d]
  const auto kernel = torch::bmm(query_kernel, key_kernel).mul_(scale);               // [H,F,F]
  const auto bias = torch::bmm(query->bias.view({H, 1, d}), key_kernel).mul_(scale);  // [H,1,F]
  // Per head the rows [V_hᵀ; W_e,hᵀ; b_v,h] of [F+E+1, d], stacked over the heads and divided by
  // H, so that one product projects and averages the heads.
  const auto value_kernel = key_value->weight.narrow(0, H * d, H * d).view({H, d, F});
  const auto edge_kernel = edge->weight.view({H, d, E});
  const auto value_bias = key_value->bias.narrow(0, H * d, H * d).view({H, d, 1});
  return {kernel.permute({1, 0, 2}).reshape({F, H * F}), bias.view({H * F}),
          torch::cat({value_kernel, edge_kernel, value_bias}, 2)
                  .permute({0, 2, 1})
                  .reshape({H * (F + E + 1), d}) *
              (1.0 / static_cast<double>(H))};
}

GraphTransformerLayerImpl::WeightStamp GraphTransformerLayerImpl::weight_stamp() const {
  WeightStamp stamp;
  const torch::Tensor* weights[5] = {&query->weight, &query->bias, &key_value->weight,
                                     &key_value->bias, &edge->weight};
  for (size_t i = 0; i < 5; ++i) {
    stamp.storages[i] = weights[i]->storage();
    stamp.offsets[i] = weights[i]->storage_offset();
    stamp.versions[i] = static_cast<int64_t>(weights[i]->_version());
  }
  return stamp;
}

bool GraphTransformerLayerImpl::WeightStamp::operator==(const WeightStamp& o) const {
  for (size_t i = 0; i < storages.size(); ++i) {
    if (!storages[i] || !storages[i].is_alias_of(o.storages[i])) return false;
  }
  return offsets == o.offsets && versions == o.versions;
}

GraphTransformerLayerImpl::WeightProducts GraphTransformerLayerImpl::weight_products() {
  if (torch::GradMode::is_enabled()) return compute_weight_products();
  std::lock_guard<std::mutex> lock(cache_mutex_);
  WeightStamp stamp = weight_stamp();
  if (!cached_products_.query_kernel.defined() || !(stamp == cached_stamp_)) {
    cached_products_ = compute_weight_products();
    cached_stamp_ = std::move(stamp);
    ++no_grad_weight_products_;
  }
  return cached_products_;
}

GraphTransformerLayerImpl::Attention GraphTransformerLayerImpl::attend(
    const torch::Tensor& x, const core::GraphBatch& graph, const WeightProducts& products,
    bool agents_only) {
  const int64_t B = x.size(0), N = graph.num_agents();
  const int64_t H = heads_, F = input_dim_;
  SMARL_CHECK(x.dim() == 3 && x.size(2) == input_dim_,
              "GraphTransformer expects x [B,V," << input_dim_ << "], got " << x.sizes());
  // The senders' rows are read from x in place. A last layer reads x twice, its agents' rows and
  // the table, through one node that sums the two gradients in one pass (models/agent_rows.h);
  // otherwise through views, the table's made before the query path so that autograd adds the
  // query path's gradient into x's before the slots' (the order of a float sum as when the rows
  // were gathered first, so the same bits).
  const AgentRows rows = agents_only ? split_agent_rows(x, N)
                                     : AgentRows{torch::Tensor(), x.reshape({B, x.size(1), F})};
  const auto& slot_rows = rows.table;
  const auto agents = agents_only ? rows.agents : x.narrow(1, 0, N);
  const auto queries =
      torch::addmm(products.query_bias, agents.reshape({B * N, F}), products.query_kernel)
          .view({B * N, H, F});
  // pooled [B·N,H,F+E+1] = [Σ_k α x_s | Σ_k α e | Σ_k α], α the masked softmax of q'·x_s.
  const auto attended =
      graph_slot_attention(queries, slot_rows, graph.senders, graph.edges, graph.mask);
  return {attended.alpha, attended.pooled, agents};
}

torch::Tensor GraphTransformerLayerImpl::attention(const torch::Tensor& x,
                                                   const core::GraphBatch& graph) {
  const int64_t B = x.size(0), N = graph.num_agents(), K = graph.num_slots();
  return attend(x, graph, weight_products(), /*agents_only=*/false)
      .alpha.view({B, N, heads_, K})
      .permute({0, 1, 3, 2})
      .contiguous();
}

torch::Tensor GraphTransformerLayerImpl::forward(const torch::Tensor& x,
                                                 const core::GraphBatch& graph, bool agents_only) {
  const int64_t B = x.size(0), N = graph.num_agents();
  const int64_t H = heads_, d = out_dim_, F = input_dim_, E = edge_dim_;
  const WeightProducts products = weight_products();
  const auto attended = attend(x, graph, products, agents_only);
  const auto message =
      torch::mm(attended.pooled.view({B * N, H * (F + E + 1)}), products.value_kernel)
          .view({B, N, d});
  // The update reads the queries' narrow view of the agents' rows: autograd sums the two
  // gradients on [B,N,F] and pads the sum to x's shape once, instead of padding each with zeros to
  // [B,V,F] and adding the two padded tensors (per element the same sum, u + q, then + the slots').
  if (agents_only) return torch::relu(update(attended.agents) + message);
  // Only the first N rows receive a message. update(x) of a 3-D x is at::linear's matmul with Wᵀ
  // and then the bias's add_: the product here, the bias with the message and the ReLU in one
  // fused pass (models/bias_message_relu.h).
  auto product = torch::matmul(x, update->weight.t());
  return bias_message_relu_(product, update->bias, message);
}

int64_t GraphTransformerLayerImpl::macs(const core::GraphShape& s, bool agents_only) const {
  const int64_t slots = s.num_agents * s.num_slots;
  // (+ the heads' [F,d] x [d,F] kernel products: once per call with gradients, once per weight
  // change without)
  return s.num_agents * input_dim_ * heads_ * input_dim_                        // q' = x M + c
         + slots * heads_ * input_dim_                                          // logits
         + slots * heads_ * (input_dim_ + edge_dim_ + 1)                        // Σ α x, e, 1
         + s.num_agents * heads_ * (input_dim_ + edge_dim_ + 1) * out_dim_      // projections
         + (agents_only ? s.num_agents : s.num_nodes) * input_dim_ * out_dim_;  // update
}

}  // namespace smarl::models
