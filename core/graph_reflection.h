// GraphReflection: an involutive symmetry of an env, written as per-column affine maps of its
// graph features and actions (an env declares it in EnvSpec::point_reflection).
//   nodes' = nodes · node_scale + node_offset   (node_scale, node_offset: [F])
//   edges' = edges · edge_scale                 (edge_scale: [E])
//   action' = action · action_scale             (action_scale: [A])
// Node types, senders and masks are unchanged. The env promises that the scene mapped by the
// symmetry (for the LiDAR and MPE double integrators: the 180° rotation about the arena centre)
// has the reflected graph on its agent and goal rows and in every active slot, up to the order of
// the slots (a masked slot may point at another node: nothing reads it), and that stepping it with
// the reflected action gives the reflected next graph with the same reward and cost. Every scale
// is ±1, and a column with scale +1 has offset 0, so applying the map twice is the identity.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "core/graph.h"

namespace smarl::core {

struct GraphReflection {
  std::vector<float> node_scale;    // [F]
  std::vector<float> node_offset;   // [F]
  std::vector<float> edge_scale;    // [E]
  std::vector<float> action_scale;  // [A]

  // The 180° rotation about (centre, centre) of a graph whose node columns 0, 1 are a position and
  // 2 .. 2 + velocity_dims - 1 its rate (negated), the other node columns type indicators (kept),
  // and whose every edge column is a difference of positions or rates (negated); every action
  // column is negated.
  static GraphReflection point_about(float centre, int64_t velocity_dims, int64_t node_dim,
                                     int64_t edge_dim, int64_t action_dim);

  // Throws InternalError unless the sizes match and the map is an involution (see above).
  void check(int64_t node_dim, int64_t edge_dim, int64_t action_dim) const;

  // The reflected graph (new node and edge tensors; the other fields shared with `graph`).
  GraphBatch apply(const GraphBatch& graph) const;
  // actions [..., A] -> the reflected actions.
  torch::Tensor apply_to_action(const torch::Tensor& action) const;
};

}  // namespace smarl::core
