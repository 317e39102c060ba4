// Softmax over the K neighbour slots of each receiver, restricted to the real (unmasked) slots. It
// equals jraph's segment softmax over the receiver's incoming edges, and a receiver with no real
// slot gets all-zero weights (so a zero message), never NaN, with finite gradients.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace smarl::models {

// logits [...] of any floating dtype; mask bool, broadcastable to logits; dim the slot axis.
// Returns weights of logits' shape: zero on masked slots, summing to 1 over the real slots.
torch::Tensor masked_softmax(const torch::Tensor& logits, const torch::Tensor& mask, int64_t dim);

}  // namespace smarl::models
