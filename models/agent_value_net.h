// Vh, the per-agent value of the reference (ValueNet with decompose=True, "DecRStateFn",
// spec/algos.md §1.6): agent embeddings [B,N,64] (with use_global_info each row concatenated with
// the agent mean -> [B,N,128]) -> MLP -> per-agent RNN -> Dense(64 -> H), one output per agent and
// cost component.
//
// Two ways to drive the recurrence:
//  * forward / evaluate_sequence: the net's own state [B,N,L,C,W] (InforMARL-Lagr's Vh);
//  * forward_with_carry: DGPPO's Vh, which has no recurrence of its own. At every step its GRU
//    (one layer) is fed the actor's hidden state as the carry and the new carry is discarded
//    (spec §1.7, §6.14); actor_carry() picks that carry (layer 0, carry 0: h for a GRU actor, c for
//    an LSTM one, as in the reference) from the actor's state.
#pragma once

#include <cstdint>

#include <torch/torch.h>

#include "core/config.h"
#include "core/graph.h"
#include "models/global_value_net.h"
#include "models/gnn.h"
#include "models/mlp.h"
#include "models/rnn.h"

namespace smarl::models {

struct AgentValueConfig {
  GnnConfig gnn = GnnConfig::with_layers(1);  // Vh_gnn_layers
  MlpConfig head;
  RnnConfig rnn;                 // DGPPO forces a one-layer GRU
  bool use_global_info = false;  // true for InforMARL-Lagr, false for DGPPO

  template <class V>
  void visit(V& v) {
    v("gnn", gnn);
    v("head", head);
    v("rnn", rnn);
    v("use_global_info", use_global_info);
  }
};

class AgentValueNetImpl : public torch::nn::Module {
 public:
  // num_outputs = H, the env's number of cost components.
  AgentValueNetImpl(const AgentValueConfig& config, const GraphDims& dims, int64_t num_outputs);

  // graph [B,...], rnn_state [B,N,L,C,W] -> value [B,N,H], rnn_state [B,N,L,C,W].
  ValueOutput forward(const core::GraphBatch& graph, const torch::Tensor& rnn_state);
  // graphs [T·B] time-major, rnn_state before step 0 -> value [T,B,N,H].
  ValueOutput evaluate_sequence(const core::GraphBatch& graphs, int64_t steps,
                                const torch::Tensor& rnn_state, int64_t chunk_len = 0);
  // DGPPO: graph [G,...], carry [G,N,W] (any G, e.g. T·B flattened) -> value [G,N,H]. Needs a
  // one-layer GRU, or no RNN (then the carry is ignored); the returned rnn_state is undefined
  // (the new carry is discarded).
  ValueOutput forward_with_carry(const core::GraphBatch& graph, const torch::Tensor& carry);

  // actor_state [...,N,L,C,W] -> carry [...,N,W] (layer 0, carry 0).
  static torch::Tensor actor_carry(const torch::Tensor& actor_state);

  torch::Tensor initial_state(int64_t num_envs, int64_t num_agents,
                              const torch::TensorOptions& options = {}) const;
  int64_t macs(const core::GraphShape& shape) const;  // one graph

 private:
  torch::Tensor embed(const core::GraphBatch& graph);  // [G,N,W]

  AgentValueConfig config_;
  Gnn gnn_{nullptr};
  Mlp head_{nullptr};
  Rnn rnn_{nullptr};
  torch::nn::Linear out_{nullptr};
};
TORCH_MODULE(AgentValueNet);

}  // namespace smarl::models
