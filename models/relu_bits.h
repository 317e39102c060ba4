// LibTorch's ReLU, forward and backward, element by element with its exact bits, for the fused
// kernels that end in a ReLU (models/layer_norm.h, models/bias_message_relu.h).
#pragma once

#include <cstdint>
#include <cstring>
#include <type_traits>

namespace smarl::models {

// LibTorch's relu (clamp_min(y, 0)): y unless 0 > y, so −0 and NaN pass as they are.
template <typename T>
inline T relu_value(T y) {
  return T(0) > y ? T(0) : y;
}

// g where LibTorch's threshold_backward keeps it (not y <= 0: also where y is NaN), else +0, as a
// bit mask: a float select in scalar loops compiled to a branch, which a ReLU's random half-zero
// pattern mispredicts (3× the LayerNorm backward's time). y is the ReLU's output.
template <typename T>
inline T through_relu(T g, T y) {
  using Bits = std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>;
  static_assert(sizeof(Bits) == sizeof(T), "float or double");
  Bits bits;
  std::memcpy(&bits, &g, sizeof bits);
  bits &= Bits(0) - static_cast<Bits>(!(y <= T(0)));
  std::memcpy(&g, &bits, sizeof g);
  return g;
}

}  // namespace smarl::models
