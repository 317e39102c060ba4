// Rows of a table by index, out[m] = table[rows[m]], whose backward adds each output row's gradient
// into its table row in one pass, in the order of `rows` (deterministic at any thread count).
// LibTorch 1.13's CPU index_select backward (index_add_) took ~1.5 ms to scatter 40k rows of 32
// floats, a few times the cost of the gather itself (`smarl bench train --profile`).
#pragma once

#include <torch/torch.h>

namespace smarl::models {

// table [R,F] (floating), rows [M] int64 in [0,R) -> [M,F]. Off the CPU: index_select.
torch::Tensor gather_rows(const torch::Tensor& table, const torch::Tensor& rows);

}  // namespace smarl::models
