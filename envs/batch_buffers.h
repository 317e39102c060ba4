// The output buffers every batched env fills row by row on the thread pool: uninitialised graph
// and step tensors shaped by the env's spec, raw pointers into them, and the action check.
#pragma once

#include <cstdint>

#include <torch/torch.h>

#include "core/graph.h"
#include "envs/vec_env.h"

namespace smarl::envs {

// Uninitialised graph tensors for B envs of `spec`: nodes [B,V,F], node_type [B,V],
// senders [B,N,K], edges [B,N,K,E], mask [B,N,K]; every row must be written by the env.
core::GraphBatch empty_graph_batch(const EnvSpec& spec, int64_t num_envs);

// A step's results for B envs, uninitialised: that graph, reward [B], cost [B,N,H], done [B].
StepResult empty_step_result(const EnvSpec& spec, int64_t num_envs);

// actions [B,N,A] (any device or dtype) checked against the spec, as contiguous CPU float32.
torch::Tensor cpu_actions(const torch::Tensor& actions, const EnvSpec& spec, int64_t num_envs);

struct GraphPointers {
  float* nodes;
  int64_t* node_type;
  int64_t* senders;
  float* edges;
  bool* mask;
};
GraphPointers pointers_of(core::GraphBatch& graph);

}  // namespace smarl::envs
