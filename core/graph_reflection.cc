#include "core/graph_reflection.h"

#include "core/errors.h"

namespace smarl::core {

namespace {
void check_signs(const std::vector<float>& scale, const char* name) {
  for (size_t c = 0; c < scale.size(); ++c) {
    SMARL_CHECK(scale[c] == 1.0f || scale[c] == -1.0f,
                name << "[" << c << "] is " << scale[c] << ", not +1 or -1");
  }
}

torch::Tensor as_tensor(const std::vector<float>& values, const torch::Tensor& like) {
  return torch::tensor(values, torch::TensorOptions().dtype(torch::kFloat32)).to(like.options());
}
}  // namespace

GraphReflection GraphReflection::point_about(float centre, int64_t velocity_dims, int64_t node_dim,
                                             int64_t edge_dim, int64_t action_dim) {
  SMARL_CHECK(2 + velocity_dims <= node_dim, "node_dim " << node_dim
                                                         << " has no room for 2 position and "
                                                         << velocity_dims << " velocity columns");
  GraphReflection r;
  r.node_scale.assign(node_dim, 1.0f);
  r.node_offset.assign(node_dim, 0.0f);
  for (int64_t c = 0; c < 2 + velocity_dims; ++c) r.node_scale[c] = -1.0f;
  r.node_offset[0] = r.node_offset[1] = 2.0f * centre;
  r.edge_scale.assign(edge_dim, -1.0f);
  r.action_scale.assign(action_dim, -1.0f);
  return r;
}

void GraphReflection::check(int64_t node_dim, int64_t edge_dim, int64_t action_dim) const {
  SMARL_CHECK(static_cast<int64_t>(node_scale.size()) == node_dim &&
                  static_cast<int64_t>(node_offset.size()) == node_dim,
              "node_scale/node_offset have " << node_scale.size() << "/" << node_offset.size()
                                             << " columns, the graph " << node_dim);
  SMARL_CHECK(static_cast<int64_t>(edge_scale.size()) == edge_dim,
              "edge_scale has " << edge_scale.size() << " columns, the graph " << edge_dim);
  SMARL_CHECK(static_cast<int64_t>(action_scale.size()) == action_dim,
              "action_scale has " << action_scale.size() << " columns, the action " << action_dim);
  check_signs(node_scale, "node_scale");
  check_signs(edge_scale, "edge_scale");
  check_signs(action_scale, "action_scale");
  for (int64_t c = 0; c < node_dim; ++c) {
    SMARL_CHECK(node_scale[c] == -1.0f || node_offset[c] == 0.0f,
                "node column " << c << " has scale +1 and offset " << node_offset[c]
                               << ": the map would not be an involution");
  }
}

GraphBatch GraphReflection::apply(const GraphBatch& graph) const {
  SMARL_CHECK(graph.nodes.size(-1) == static_cast<int64_t>(node_scale.size()) &&
                  graph.edges.size(-1) == static_cast<int64_t>(edge_scale.size()),
              "graph with " << graph.nodes.size(-1) << " node and " << graph.edges.size(-1)
                            << " edge columns, reflection for " << node_scale.size() << " and "
                            << edge_scale.size());
  GraphBatch out = graph;
  out.nodes =
      graph.nodes * as_tensor(node_scale, graph.nodes) + as_tensor(node_offset, graph.nodes);
  out.edges = graph.edges * as_tensor(edge_scale, graph.edges);
  return out;
}

torch::Tensor GraphReflection::apply_to_action(const torch::Tensor& action) const {
  SMARL_CHECK(
      action.size(-1) == static_cast<int64_t>(action_scale.size()),
      "action with " << action.size(-1) << " columns, reflection for " << action_scale.size());
  return action * as_tensor(action_scale, action);
}

}  // namespace smarl::core
