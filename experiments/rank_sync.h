// What the ranks of a data-parallel run (core/distributed.h) check and share besides the
// gradients: that they agree before training, that their networks are still equal after it, and
// the mean over the ranks of the figures each logs from its own data.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/distributed.h"
#include "core/metrics.h"

namespace smarl::experiments {

// Stops every rank (one line each, core::Error) unless all ranks hold rank 0's `value`: otherwise
// their collectives would not line up. `what` names it in the messages, `hint` says what to fix.
void stop_unless_ranks_agree(core::Communicator& ranks, uint64_t value, const std::string& what,
                             const std::string& hint);

// core::Error unless every parameter equals rank 0's bit for bit (the averaged steps keep them
// equal; a difference means the ranks ran different configurations or code).
void check_ranks_in_sync(core::Communicator& ranks, const std::vector<torch::Tensor>& parameters);

// `row` with every value but the timings (time/*, which keep this rank's own seconds) replaced by
// its mean over the ranks, keys and their order unchanged: the
// losses, clip fractions, entropies and safe-data fractions of each rank's own minibatches become
// those of the whole iteration (ranks hold equal amounts of data), and figures the ranks share
// (the gradient norms, equal on every rank) stay as they are (bit for bit when the world size is a
// power of two). Every rank must log the same keys in the same order; otherwise every rank stops
// (stop_unless_ranks_agree).
core::MetricsRow average_over_ranks(const core::MetricsRow& row, core::Communicator& ranks);

}  // namespace smarl::experiments
