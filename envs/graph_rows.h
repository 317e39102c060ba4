// One env's rows of the batched graph tensors (core/graph.h's GraphBatch), the part an env's graph
// writer fills: raw pointers, so per-env writers need neither torch nor the batch layout.
#pragma once

#include <cstdint>

namespace smarl::envs {

struct GraphRows {
  float* nodes;      // [V,F]
  int64_t* senders;  // [N,K]
  float* edges;      // [N,K,E]
  bool* mask;        // [N,K]
};

}  // namespace smarl::envs
