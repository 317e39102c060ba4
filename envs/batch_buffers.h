// The output buffers every batched env fills row by row on the thread pool: uninitialised graph
// and step tensors shaped by the env's spec, one env's rows of them, and the action check.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "core/graph.h"
#include "core/thread_pool.h"
#include "envs/graph_rows.h"
#include "envs/vec_env.h"

namespace smarl::envs {

// Uninitialised graph tensors for B envs of `spec`: nodes [B,V,F], node_type [B,V],
// senders [B,N,K], edges [B,N,K,E], mask [B,N,K]; every row must be written by the env.
core::GraphBatch empty_graph_batch(const EnvSpec& spec, int64_t num_envs);

// A step's results for B envs, uninitialised: that graph, reward [B], cost [B,N,H], done [B].
StepResult empty_step_result(const EnvSpec& spec, int64_t num_envs);

// actions [B,N,A] (any device or dtype) checked against the spec, as contiguous CPU float32.
torch::Tensor cpu_actions(const torch::Tensor& actions, const EnvSpec& spec, int64_t num_envs);

// Env b's rows of `graph` (shaped by `spec`), after copying `node_types` [V] into its node_type
// row: the node types are fixed per env, so every writer starts from the same row.
GraphRows env_rows(core::GraphBatch& graph, const EnvSpec& spec, int64_t b,
                   const std::vector<int64_t>& node_types);

// A new graph batch of `num_envs` envs, written on `pool`: write_rows(b, rows) fills env b's
// GraphRows (its node_type row is already `node_types`).
template <class WriteRows>
core::GraphBatch fill_graph_batch(core::ThreadPool& pool, const EnvSpec& spec, int64_t num_envs,
                                  const std::vector<int64_t>& node_types,
                                  const WriteRows& write_rows) {
  core::GraphBatch graph = empty_graph_batch(spec, num_envs);
  pool.parallel_for(num_envs, [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) write_rows(b, env_rows(graph, spec, b, node_types));
  });
  return graph;
}

}  // namespace smarl::envs
