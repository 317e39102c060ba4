// The AttentionAggregation layer of the reference (spec/algos.md §1.2), an alternative to the
// GraphTransformer selected by GnnConfig::layer. For receiver agent i and its real slots k:
//   msg_k = Dense(-> msg_dim)(MLP_msg([e_k, x_{s_k}, x_i]))
//   g_k   = softmax over the real slots of Dense(-> 1)(MLP_attn(msg_k))
//   x'_i  = Dense(-> out_dim)(MLP_update([x_i, Σ_k g_k msg_k]))
// The three MLPs use ReLU, LayerNorm and act_final = false; there is no activation after the last
// Dense. Non-agent nodes aggregate nothing: x'_j = Dense(MLP_update([x_j, 0])).
// The reference gives the hidden sizes no defaults (it never builds this layer); ours are in
// GnnConfig.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "core/graph.h"
#include "models/mlp.h"

namespace smarl::models {

struct AttentionAggregationSizes {
  std::vector<int> message_hidden;
  std::vector<int> attention_hidden;
  std::vector<int> update_hidden;
};

class AttentionAggregationLayerImpl : public torch::nn::Module {
 public:
  AttentionAggregationLayerImpl(int64_t input_dim, int64_t edge_dim, int64_t msg_dim,
                                int64_t out_dim, const AttentionAggregationSizes& sizes);

  // x [B,V,input_dim] -> [B,V,out_dim], or [B,N,out_dim] when agents_only.
  torch::Tensor forward(const torch::Tensor& x, const core::GraphBatch& graph,
                        bool agents_only = false);

  int64_t out_dim() const { return out_dim_; }
  int64_t macs(const core::GraphShape& shape, bool agents_only) const;

 private:
  Mlp message_mlp_{nullptr}, attention_mlp_{nullptr}, update_mlp_{nullptr};
  torch::nn::Linear message_out_{nullptr}, attention_out_{nullptr}, update_out_{nullptr};
  int64_t input_dim_, msg_dim_, out_dim_;
};
TORCH_MODULE(AttentionAggregationLayer);

}  // namespace smarl::models
