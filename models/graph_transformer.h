// The GraphTransformer layer of the reference (spec/algos.md §1.2), on the dense slot layout of
// core::GraphBatch. For receiver agent i with real slots k (sender s_k, edge feature e_k):
//   logit_{k,h} = <q_h(x_i), k_h(x_{s_k})> / sqrt(d)          (d = out_dim, the per-head width)
//   α_{k,h}     = softmax over the real slots of i, per head
//   m_i         = mean_h Σ_k α_{k,h} (v_h(x_{s_k}) + W_e,h e_k)
//   x'_i        = ReLU(W x_i + b + m_i)
// q, k, v are Dense layers with bias, W_e has none; all kernels orthogonal, biases zero.
// Non-agent nodes receive nothing, so x'_j = ReLU(W x_j + b): the reference updates every node the
// same way (its only other receiver is the pad node, on masked edges), so stacking two layers
// carries two-hop information (agent <- hit <- ...) exactly as it does.
//
// Computed without per-slot keys or values: the fused op reads the senders' input rows x_s in
// place (by index into x [B,V,F], DESIGN §11), the query is taken back through the key kernel, q'_h
// = K_hᵀ q_h (as one product of x_i with the heads' W_q,hᵀ K_h), so that logit_{k,h} = <q'_h,
// x_{s_k}> / sqrt(d) (the key bias adds <q_h, b_k,h> to every slot of a head, which the softmax
// removes), and the message is projected after the sum over slots: m_i = mean_h (V_h Σ_k α x_{s_k}
// + b_v,h Σ_k α + W_e,h Σ_k α e_k). The same function as the per-slot form up to float rounding,
// with F (7 or 32) instead of 2·heads·d (192 or 384) values per slot; q is computed for the N
// agents only. The logits, the masked softmax and the three sums over slots are one fused op
// (models/slot_attention.h).
#pragma once

#include <array>
#include <cstdint>
#include <mutex>

#include <torch/torch.h>

#include "core/graph.h"

namespace smarl::models {

// x [B,V,F] -> per-slot sender rows [B,N,K,F]: index_select on the flattened [B·V,F] rows.
torch::Tensor gather_senders(const torch::Tensor& x, const torch::Tensor& senders);

class GraphTransformerLayerImpl : public torch::nn::Module {
 public:
  GraphTransformerLayerImpl(int64_t input_dim, int64_t edge_dim, int64_t out_dim, int64_t heads);

  // x [B,V,input_dim]; graph supplies senders [B,N,K], edges [B,N,K,E], mask [B,N,K].
  // Returns [B,V,out_dim], or [B,N,out_dim] (the agents only) when agents_only, which a last layer
  // uses to skip updating nodes nobody reads.
  torch::Tensor forward(const torch::Tensor& x, const core::GraphBatch& graph,
                        bool agents_only = false);

  // The attention weights α [B,N,K,heads] for these inputs (for tests and inspection).
  torch::Tensor attention(const torch::Tensor& x, const core::GraphBatch& graph);

  int64_t out_dim() const { return out_dim_; }
  int64_t heads() const { return heads_; }
  // How many times the weight products were formed without gradients (kept products are not
  // formed again; for tests).
  int64_t no_grad_weight_products() const { return no_grad_weight_products_; }
  // Multiply-accumulates of one forward on one graph of `shape` (softmax not counted).
  int64_t macs(const core::GraphShape& shape, bool agents_only) const;

  // Parameters, exposed for tests that write the layer out by hand:
  torch::nn::Linear query{nullptr};      // input_dim -> heads·out_dim
  torch::nn::Linear key_value{nullptr};  // input_dim -> 2·heads·out_dim, rows [k | v]
  torch::nn::Linear edge{nullptr};       // edge_dim -> heads·out_dim, no bias
  torch::nn::Linear update{nullptr};     // input_dim -> out_dim

 private:
  struct Attention {
    torch::Tensor alpha;   // [B·N,H,K]
    torch::Tensor pooled;  // [B·N,H,F+E+1]: Σ_k α x_s, Σ_k α e, Σ_k α per head
    torch::Tensor
        agents;  // x.narrow(1, 0, N), the queries' input (a last layer's update reuses it)
  };
  // The products of the weights alone, the same whatever the inputs: the query kernel
  // [F,H·F] and bias [H·F] of q' = x M + c, and the value kernel [H·(F+E+1),d] that projects and
  // averages the heads.
  struct WeightProducts {
    torch::Tensor query_kernel, query_bias, value_kernel;
  };
  WeightProducts compute_weight_products() const;
  // compute_weight_products(), kept while no weight changes when gradients are off (rollouts,
  // value recomputation, evaluation: the small batches of a rollout step paid the products at
  // every call). With gradients on they are recomputed, in the autograd graph. A change is seen
  // through the weights' storages (set_data, set_, Module::to, torch::load replace them) and
  // version counters (in-place ops, copy_, optimiser steps move them); a write through
  // Tensor::data() or a raw pointer is not seen.
  WeightProducts weight_products();

  // Identifies the weights' values: their storages (held, so that a freed one's address cannot
  // come back as another's), offsets and in-place version counters.
  struct WeightStamp {
    std::array<c10::Storage, 5> storages;
    std::array<int64_t, 5> offsets{}, versions{};
    bool operator==(const WeightStamp& o) const;
  };
  WeightStamp weight_stamp() const;

  // agents_only: x is read by the agents' rows and the table alone (a last layer).
  Attention attend(const torch::Tensor& x, const core::GraphBatch& graph,
                   const WeightProducts& products, bool agents_only);

  std::mutex cache_mutex_;
  WeightStamp cached_stamp_;
  WeightProducts cached_products_;
  int64_t no_grad_weight_products_ = 0;

  int64_t input_dim_, edge_dim_, out_dim_, heads_;
};
TORCH_MODULE(GraphTransformerLayer);

}  // namespace smarl::models
