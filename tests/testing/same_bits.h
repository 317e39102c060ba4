// Two tensors with the same bit patterns, signed zeros and NaN payloads included (torch::equal
// compares with ==, which takes −0 for +0). Float or double.
#pragma once

#include <torch/torch.h>

namespace smarl::testing {

inline bool same_bits(const torch::Tensor& a, const torch::Tensor& b) {
  const auto bits = a.scalar_type() == torch::kFloat64 ? torch::kInt64 : torch::kInt32;
  return a.sizes() == b.sizes() && a.scalar_type() == b.scalar_type() &&
         torch::equal(a.contiguous().view(bits), b.contiguous().view(bits));
}

}  // namespace smarl::testing
