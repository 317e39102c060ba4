// The GNN stack (spec/algos.md §1.3): `layers` message-passing layers, layer i of width msg_dim
// except the last, of width out_dim; the first reads the raw node features. It returns the agent
// rows of the last layer, which is what every network of the reference reads (type_nodes(0, N)).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/config.h"
#include "core/graph.h"

namespace smarl::models {

// Node and edge feature widths of the env (EnvSpec node_dim, edge_dim).
struct GraphDims {
  int64_t node_dim = 0;  // F
  int64_t edge_dim = 0;  // E
};

struct GnnConfig {
  std::string layer = "graph_transformer";  // or "attention_aggregation"
  int layers = 2;
  int msg_dim = 32;  // width of every layer but the last
  int out_dim = 64;  // width of the last layer
  int heads = 3;     // attention heads (graph_transformer)
  // Hidden sizes of the three MLPs of attention_aggregation (the reference gives none).
  std::vector<int> message_hidden = {64, 64};
  std::vector<int> attention_hidden = {64, 64};
  std::vector<int> update_hidden = {64, 64};

  static GnnConfig with_layers(int layers) {
    GnnConfig config;
    config.layers = layers;
    return config;
  }

  template <class V>
  void visit(V& v) {
    v("layer", layer, core::OneOf{{"graph_transformer", "attention_aggregation"}});
    v("layers", layers, core::Range<int>{1, 64});
    v("msg_dim", msg_dim, core::Range<int>{1, 1 << 16});
    v("out_dim", out_dim, core::Range<int>{1, 1 << 16});
    v("heads", heads, core::Range<int>{1, 256});
    v("message_hidden", message_hidden, core::Range<int>{1, 1 << 16});
    v("attention_hidden", attention_hidden, core::Range<int>{1, 1 << 16});
    v("update_hidden", update_hidden, core::Range<int>{1, 1 << 16});
  }
};

class GnnImpl : public torch::nn::Module {
 public:
  GnnImpl(const GnnConfig& config, const GraphDims& dims);

  // graph [B,...] -> agent embeddings [B,N,out_dim].
  torch::Tensor forward(const core::GraphBatch& graph);

  int64_t out_dim() const { return config_.out_dim; }
  int64_t macs(const core::GraphShape& shape) const;  // one graph

  // The layers in order, each a GraphTransformerLayer or an AttentionAggregationLayer.
  const std::vector<std::shared_ptr<torch::nn::Module>>& layers() const { return layers_; }

 private:
  GnnConfig config_;
  std::vector<std::shared_ptr<torch::nn::Module>> layers_;
};
TORCH_MODULE(Gnn);

}  // namespace smarl::models
