#include "models/attention_aggregation.h"

#include "core/errors.h"
#include "models/graph_transformer.h"
#include "models/init.h"
#include "models/masked_softmax.h"

namespace smarl::models {

namespace {
MlpConfig hidden_mlp(const std::vector<int>& sizes) {
  MlpConfig config;
  config.hidden_sizes = sizes;
  config.act_final = false;
  return config;
}
}  // namespace

AttentionAggregationLayerImpl::AttentionAggregationLayerImpl(int64_t input_dim, int64_t edge_dim,
                                                             int64_t msg_dim, int64_t out_dim,
                                                             const AttentionAggregationSizes& sizes)
    : input_dim_(input_dim), msg_dim_(msg_dim), out_dim_(out_dim) {
  message_mlp_ = register_module("message_mlp",
                                 Mlp(edge_dim + 2 * input_dim, hidden_mlp(sizes.message_hidden)));
  message_out_ =
      register_module("message_out", torch::nn::Linear(message_mlp_->output_dim(), msg_dim));
  attention_mlp_ =
      register_module("attention_mlp", Mlp(msg_dim, hidden_mlp(sizes.attention_hidden)));
  attention_out_ =
      register_module("attention_out", torch::nn::Linear(attention_mlp_->output_dim(), 1));
  update_mlp_ =
      register_module("update_mlp", Mlp(input_dim + msg_dim, hidden_mlp(sizes.update_hidden)));
  update_out_ =
      register_module("update_out", torch::nn::Linear(update_mlp_->output_dim(), out_dim));
  init_orthogonal(message_out_);
  init_orthogonal(attention_out_);
  init_orthogonal(update_out_);
}

torch::Tensor AttentionAggregationLayerImpl::forward(const torch::Tensor& x,
                                                     const core::GraphBatch& graph,
                                                     bool agents_only) {
  const int64_t V = x.size(1), N = graph.num_agents(), K = graph.num_slots();
  SMARL_CHECK(x.dim() == 3 && x.size(2) == input_dim_,
              "AttentionAggregation expects x [B,V," << input_dim_ << "], got " << x.sizes());
  const auto receivers = x.narrow(1, 0, N).unsqueeze(2).expand({-1, -1, K, -1});  // [B,N,K,F]
  const auto inputs = torch::cat({graph.edges, gather_senders(x, graph.senders), receivers}, -1);
  const auto message = message_out_(message_mlp_(inputs));                   // [B,N,K,msg]
  const auto gate = masked_softmax(attention_out_(attention_mlp_(message)),  // [B,N,K,1]
                                   graph.mask.unsqueeze(-1), 2);
  const auto aggregated = (gate * message).sum(2);  // [B,N,msg]
  if (agents_only) {
    return update_out_(update_mlp_(torch::cat({x.narrow(1, 0, N), aggregated}, -1)));
  }
  const auto padded = torch::constant_pad_nd(aggregated, {0, 0, 0, V - N});
  return update_out_(update_mlp_(torch::cat({x, padded}, -1)));
}

int64_t AttentionAggregationLayerImpl::macs(const core::GraphShape& s, bool agents_only) const {
  const int64_t slots = s.num_agents * s.num_slots;
  const int64_t rows = agents_only ? s.num_agents : s.num_nodes;
  const auto linear = [](const torch::nn::Linear& l) {
    return l->weight.size(0) * l->weight.size(1);
  };
  return message_mlp_->macs(slots) + slots * linear(message_out_) + attention_mlp_->macs(slots) +
         slots * linear(attention_out_) + slots * msg_dim_ + update_mlp_->macs(rows) +
         rows * linear(update_out_);
}

}  // namespace smarl::models
