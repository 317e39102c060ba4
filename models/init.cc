#include "models/init.h"

#include <cmath>

namespace smarl::models {

void init_orthogonal(const torch::nn::Linear& linear, double scale) {
  torch::NoGradGuard no_grad;
  torch::nn::init::orthogonal_(linear->weight, scale);
  if (linear->bias.defined()) linear->bias.zero_();
}

void init_orthogonal_rows(torch::Tensor weight, int64_t begin, int64_t rows, double scale) {
  torch::NoGradGuard no_grad;
  auto block = torch::empty({rows, weight.size(1)}, weight.options());
  torch::nn::init::orthogonal_(block, scale);
  weight.narrow(0, begin, rows).copy_(block);
}

void init_lecun_normal_rows(torch::Tensor weight, int64_t begin, int64_t rows) {
  torch::NoGradGuard no_grad;
  // flax variance_scaling(1, fan_in, "truncated_normal"): the std of a unit normal truncated to
  // [-2, 2] is 0.8796256610342398, so the sample is divided by it to reach std 1/sqrt(fan_in).
  constexpr double kTruncatedStd = 0.87962566103423978;
  const double std = 1.0 / std::sqrt(static_cast<double>(weight.size(1))) / kTruncatedStd;
  // Inverse-CDF sampling of the truncated normal: u uniform on [Φ(-2), Φ(2)], x = √2 erfinv(2u-1).
  const double lo = 0.5 * std::erfc(2.0 / std::sqrt(2.0));
  const double hi = 1.0 - lo;
  auto u = torch::empty({rows, weight.size(1)}, weight.options()).uniform_(lo, hi);
  weight.narrow(0, begin, rows).copy_(torch::erfinv(u * 2.0 - 1.0) * (std::sqrt(2.0) * std));
}

}  // namespace smarl::models
