#include "models/global_value_net.h"

#include "core/errors.h"
#include "models/flop_counter.h"
#include "models/init.h"

namespace smarl::models {

GlobalValueNetImpl::GlobalValueNetImpl(const GlobalValueConfig& config, const GraphDims& dims)
    : config_(config) {
  gnn_ = register_module("gnn", Gnn(config.gnn, dims));
  head_ = register_module("head", Mlp(gnn_->out_dim(), config.head));
  const int64_t width = head_->output_dim();
  if (config.rnn.enabled) rnn_ = register_module("rnn", Rnn(config.rnn, width));
  out_ = register_module("out", torch::nn::Linear(width, 1));
  init_orthogonal(out_);
}

torch::Tensor GlobalValueNetImpl::embed(const core::GraphBatch& graph) {
  count_network_pass(graph.num_envs(), macs(graph.shape()));
  return head_(gnn_(graph).mean(1, /*keepdim=*/true));
}

ValueOutput GlobalValueNetImpl::forward(const core::GraphBatch& graph,
                                        const torch::Tensor& rnn_state) {
  auto x = embed(graph);  // [B,1,W]
  auto state = rnn_state;
  if (rnn_) {
    auto out = rnn_->step(x, rnn_state);
    x = out.output;
    state = out.state;
  }
  return {out_(x).view({-1}), state};
}

ValueOutput GlobalValueNetImpl::evaluate_sequence(const core::GraphBatch& graphs, int64_t steps,
                                                  const torch::Tensor& rnn_state,
                                                  int64_t chunk_len) {
  SMARL_CHECK(steps > 0 && graphs.num_envs() % steps == 0,
              graphs.num_envs() << " graphs do not split into " << steps << " steps");
  const int64_t B = graphs.num_envs() / steps;
  auto x = embed(graphs);
  x = x.view({steps, B, 1, x.size(-1)});
  auto state = rnn_state;
  if (rnn_) {
    auto out = rnn_->scan(x, rnn_state, chunk_len);
    x = out.output;
    state = out.state;
  }
  return {out_(x).view({steps, B}), state};
}

torch::Tensor GlobalValueNetImpl::initial_state(int64_t num_envs,
                                                const torch::TensorOptions& options) const {
  return zero_rnn_state(config_.rnn, head_->output_dim(), {num_envs, 1}, options);
}

int64_t GlobalValueNetImpl::macs(const core::GraphShape& shape) const {
  const int64_t W = head_->output_dim();
  return gnn_->macs(shape) + head_->macs(1) + (rnn_ ? rnn_->macs(1) : 0) + W;
}

}  // namespace smarl::models
