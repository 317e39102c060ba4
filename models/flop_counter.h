// The floating-point operations the networks ran in this process, counted from their own
// multiply-accumulate counts (each network's macs(shape) per graph) at each network's embedding
// entry, so that a training loop's achieved GFLOP/s can be put next to the machine's matmul
// GFLOP/s. One MAC is 2 FLOP; a pass run while autograd records is counted as forward and
// backward, 3× its forward (the convention of `smarl bench models`): the update differentiates
// every such pass, the rollouts and value recomputations run without autograd.
#pragma once

#include <cstdint>

namespace smarl::models {

// Adds one network pass over `graphs` graphs of `macs_per_graph` multiply-accumulates each.
void count_network_pass(int64_t graphs, int64_t macs_per_graph);

// FLOP counted since the process started (all threads).
double counted_flop();

}  // namespace smarl::models
