#include "models/agent_value_net.h"

#include "core/errors.h"
#include "models/flop_counter.h"
#include "models/init.h"

namespace smarl::models {

AgentValueNetImpl::AgentValueNetImpl(const AgentValueConfig& config, const GraphDims& dims,
                                     int64_t num_outputs)
    : config_(config) {
  SMARL_CHECK(num_outputs >= 1, "Vh needs at least one cost component");
  gnn_ = register_module("gnn", Gnn(config.gnn, dims));
  const int64_t head_input = gnn_->out_dim() * (config.use_global_info ? 2 : 1);
  head_ = register_module("head", Mlp(head_input, config.head));
  const int64_t width = head_->output_dim();
  if (config.rnn.enabled) rnn_ = register_module("rnn", Rnn(config.rnn, width));
  out_ = register_module("out", torch::nn::Linear(width, num_outputs));
  init_orthogonal(out_);
}

torch::Tensor AgentValueNetImpl::embed(const core::GraphBatch& graph) {
  count_network_pass(graph.num_envs(), macs(graph.shape()));
  auto x = gnn_(graph);  // [G,N,64]
  if (config_.use_global_info) {
    x = torch::cat({x, x.mean(1, /*keepdim=*/true).expand_as(x)}, -1);
  }
  return head_(x);
}

ValueOutput AgentValueNetImpl::forward(const core::GraphBatch& graph,
                                       const torch::Tensor& rnn_state) {
  auto x = embed(graph);
  auto state = rnn_state;
  if (rnn_) {
    auto out = rnn_->step(x, rnn_state);
    x = out.output;
    state = out.state;
  }
  return {out_(x), state};
}

ValueOutput AgentValueNetImpl::evaluate_sequence(const core::GraphBatch& graphs, int64_t steps,
                                                 const torch::Tensor& rnn_state,
                                                 int64_t chunk_len) {
  SMARL_CHECK(steps > 0 && graphs.num_envs() % steps == 0,
              graphs.num_envs() << " graphs do not split into " << steps << " steps");
  const int64_t B = graphs.num_envs() / steps, N = graphs.num_agents();
  auto x = embed(graphs);
  x = x.view({steps, B, N, x.size(-1)});
  auto state = rnn_state;
  if (rnn_) {
    auto out = rnn_->scan(x, rnn_state, chunk_len);
    x = out.output;
    state = out.state;
  }
  return {out_(x), state};
}

ValueOutput AgentValueNetImpl::forward_with_carry(const core::GraphBatch& graph,
                                                  const torch::Tensor& carry) {
  const auto x = embed(graph);  // [G,N,W]
  // Without RNN (the reference's --no-rnn) Vh has no GRU and the carry is ignored.
  if (!rnn_) return {out_(x), torch::Tensor()};
  SMARL_CHECK(config_.rnn.cell == "gru" && config_.rnn.layers == 1,
              "forward_with_carry needs a one-layer GRU (DGPPO's Vh)");
  SMARL_CHECK(carry.sizes() == x.sizes(),
              "carry must be [G,N,W] = " << x.sizes() << ", got " << carry.sizes());
  const auto out = rnn_->step(x, carry.unsqueeze(-2).unsqueeze(-2));  // state [G,N,1,1,W]
  return {out_(out.output), torch::Tensor()};
}

torch::Tensor AgentValueNetImpl::actor_carry(const torch::Tensor& actor_state) {
  return actor_state.select(-3, 0).select(-2, 0);
}

torch::Tensor AgentValueNetImpl::initial_state(int64_t num_envs, int64_t num_agents,
                                               const torch::TensorOptions& options) const {
  return zero_rnn_state(config_.rnn, head_->output_dim(), {num_envs, num_agents}, options);
}

int64_t AgentValueNetImpl::macs(const core::GraphShape& shape) const {
  const int64_t N = shape.num_agents;
  return gnn_->macs(shape) + head_->macs(N) + (rnn_ ? rnn_->macs(N) : 0) +
         N * out_->weight.size(0) * out_->weight.size(1);
}

}  // namespace smarl::models
