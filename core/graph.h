// GraphBatch: the one type shared by envs and models (DESIGN §6).
//
// Agents are the only receivers. Every agent has K neighbour slots (other agents in range, goals,
// landmarks, LiDAR hits, obstacles), masked when empty, so every shape is static and a layer costs
// O(B·N·K) with no scatter:
//   nodes     [B, V, F]     float32, features of every node; rows 0..N-1 are the agents
//   node_type [B, V]        int64, a NodeType value per node
//   senders   [B, N, K]     int64, index into V of the node sending into each slot
//   edges     [B, N, K, E]  float32, edge features (receiver minus sender, spec/envs.md §2)
//   mask      [B, N, K]     bool, true for a real edge
// A masked slot still holds a valid sender index (any node) and finite features.
#pragma once

#include <cstdint>
#include <string>

#include <torch/torch.h>

namespace smarl::core {

enum class NodeType : int64_t {
  kPad = -1,
  kAgent = 0,
  kGoal = 1,
  kLidarHit = 2,
  kObstacle = 3,
  kLandmark = 4,
  kObject = 5,  // a pushed body (box, bar) in contact tasks
};

struct GraphShape {
  int64_t num_envs = 0;    // B
  int64_t num_nodes = 0;   // V
  int64_t num_agents = 0;  // N
  int64_t num_slots = 0;   // K
  int64_t node_dim = 0;    // F
  int64_t edge_dim = 0;    // E
};

struct GraphBatch {
  torch::Tensor nodes;      // [B,V,F] float32
  torch::Tensor node_type;  // [B,V] int64
  torch::Tensor senders;    // [B,N,K] int64
  torch::Tensor edges;      // [B,N,K,E] float32
  torch::Tensor mask;       // [B,N,K] bool

  // Zero-filled tensors of the given shape on CPU, every slot masked and pointing at node 0.
  static GraphBatch zeros(const GraphShape& shape);

  GraphShape shape() const;
  int64_t num_envs() const { return nodes.size(0); }
  int64_t num_nodes() const { return nodes.size(1); }
  int64_t num_agents() const { return senders.size(1); }
  int64_t num_slots() const { return senders.size(2); }

  // Throws InternalError naming the field when shapes, dtypes, devices or index ranges are wrong:
  // ranks, agreeing B/V/N/K, N <= V, senders in [0, V), the first N nodes of type kAgent, finite
  // features.
  void validate() const;

  GraphBatch to(const torch::Device& device) const;
  // Envs [begin, end) (views, no copy).
  GraphBatch slice_envs(int64_t begin, int64_t end) const;
  // A deep copy (clone of every tensor).
  GraphBatch clone() const;
};

}  // namespace smarl::core
