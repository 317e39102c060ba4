// Vl, the centralised value of the reference (ValueNet with decompose=False, "RStateFn",
// spec/algos.md §1.6): agent embeddings -> mean over the agents -> MLP -> RNN with one row per
// graph -> Dense(64 -> 1), no output activation. Goal, hit and other nodes only enter through
// message passing; the pooling is over the agents.
// Shapes: graph [B,...], rnn_state [B,1,L,C,W] (layout in models/rnn.h), value [B].
#pragma once

#include <cstdint>

#include <torch/torch.h>

#include "core/config.h"
#include "core/graph.h"
#include "models/gnn.h"
#include "models/mlp.h"
#include "models/rnn.h"

namespace smarl::models {

struct GlobalValueConfig {
  GnnConfig gnn = GnnConfig::with_layers(2);  // Vl_gnn_layers
  MlpConfig head;
  RnnConfig rnn;

  template <class V>
  void visit(V& v) {
    v("gnn", gnn);
    v("head", head);
    v("rnn", rnn);
  }
};

struct ValueOutput {
  torch::Tensor value;      // Vl: [B] (or [T,B]); Vh: [B,N,H] (or [T,B,N,H])
  torch::Tensor rnn_state;  // the state after the (last) step
};

class GlobalValueNetImpl : public torch::nn::Module {
 public:
  GlobalValueNetImpl(const GlobalValueConfig& config, const GraphDims& dims);

  // graph [B,...], rnn_state [B,1,L,C,W] -> value [B], rnn_state [B,1,L,C,W].
  ValueOutput forward(const core::GraphBatch& graph, const torch::Tensor& rnn_state);
  // graphs [T·B] time-major, rnn_state before step 0 -> value [T,B]; chunk_len as in Rnn::scan.
  ValueOutput evaluate_sequence(const core::GraphBatch& graphs, int64_t steps,
                                const torch::Tensor& rnn_state, int64_t chunk_len = 0);

  torch::Tensor initial_state(int64_t num_envs, const torch::TensorOptions& options = {}) const;
  int64_t macs(const core::GraphShape& shape) const;  // one graph

 private:
  torch::Tensor embed(const core::GraphBatch& graph);  // [G,1,W]

  GlobalValueConfig config_;
  Gnn gnn_{nullptr};
  Mlp head_{nullptr};
  Rnn rnn_{nullptr};
  torch::nn::Linear out_{nullptr};
};
TORCH_MODULE(GlobalValueNet);

}  // namespace smarl::models
