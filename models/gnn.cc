#include "models/gnn.h"

#include "core/errors.h"
#include "models/attention_aggregation.h"
#include "models/graph_transformer.h"

namespace smarl::models {

GnnImpl::GnnImpl(const GnnConfig& config, const GraphDims& dims) : config_(config) {
  SMARL_CHECK(config.layers >= 1, "a GNN needs at least one layer");
  int64_t in = dims.node_dim;
  for (int i = 0; i < config.layers; ++i) {
    const int64_t out = i + 1 == config.layers ? config.out_dim : config.msg_dim;
    const std::string name = "layer" + std::to_string(i);
    if (config.layer == "graph_transformer") {
      layers_.push_back(
          register_module(name, GraphTransformerLayer(in, dims.edge_dim, out, config.heads)));
    } else {
      SMARL_CHECK(config.layer == "attention_aggregation", "unknown GNN layer " << config.layer);
      const AttentionAggregationSizes sizes{config.message_hidden, config.attention_hidden,
                                            config.update_hidden};
      layers_.push_back(register_module(
          name, AttentionAggregationLayer(in, dims.edge_dim, config.msg_dim, out, sizes)));
    }
    in = out;
  }
}

torch::Tensor GnnImpl::forward(const core::GraphBatch& graph) {
  auto x = graph.nodes;
  for (size_t i = 0; i < layers_.size(); ++i) {
    const bool last = i + 1 == layers_.size();
    if (auto* gt = dynamic_cast<GraphTransformerLayerImpl*>(layers_[i].get())) {
      x = gt->forward(x, graph, last);
    } else {
      x = static_cast<AttentionAggregationLayerImpl*>(layers_[i].get())->forward(x, graph, last);
    }
  }
  return x;
}

int64_t GnnImpl::macs(const core::GraphShape& shape) const {
  int64_t total = 0;
  for (size_t i = 0; i < layers_.size(); ++i) {
    const bool last = i + 1 == layers_.size();
    if (auto* gt = dynamic_cast<GraphTransformerLayerImpl*>(layers_[i].get())) {
      total += gt->macs(shape, last);
    } else {
      total += static_cast<AttentionAggregationLayerImpl*>(layers_[i].get())->macs(shape, last);
    }
  }
  return total;
}

}  // namespace smarl::models
