// Initialisers of the reference (flax): orthogonal kernels, lecun-normal RNN input kernels, zero
// biases (spec/algos.md §1.1, §1.4). They draw from LibTorch's default generator, so
// torch::manual_seed makes a network's initial weights reproducible.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace smarl::models {

// weight [out,in] <- scale · orthogonal, bias <- 0. LibTorch's orthogonal_ on the [out,in] weight
// has the distribution of flax's orthogonal() on its [in,out] kernel.
void init_orthogonal(const torch::nn::Linear& linear, double scale = 1.0);

// Rows [begin, begin+rows) of `weight` [out,in] <- scale · orthogonal. Fused layers (k|v, the three
// GRU gates) initialise each block on its own, as the reference's separate Dense layers do: one
// orthogonal draw of the stacked matrix would have a different distribution.
void init_orthogonal_rows(torch::Tensor weight, int64_t begin, int64_t rows, double scale = 1.0);

// Rows [begin, begin+rows) of `weight` [out,in] <- flax lecun_normal: a normal truncated to
// ±2 standard deviations, rescaled so the final standard deviation is 1/sqrt(in).
void init_lecun_normal_rows(torch::Tensor weight, int64_t begin, int64_t rows);

}  // namespace smarl::models
