#include "models/tanh_normal.h"

#include <cmath>

#include "core/errors.h"

namespace smarl::models {

namespace {
constexpr double kLog2 = 0.69314718055994530942;
constexpr double kHalfLog2Pi = 0.91893853320467274178;
}  // namespace

torch::Tensor log_ndtr(const torch::Tensor& z) {
  // Both branches are evaluated on clamped inputs so that the branch torch::where drops never
  // produces inf or NaN (its zero gradient would otherwise turn into NaN).
  // Where erfc is still accurate and the series' first omitted term (945/z¹⁰) is below the dtype's
  // precision: TFP's split points.
  const double kSplit = z.scalar_type() == torch::kFloat64 ? -20.0 : -10.0;
  const auto upper = z.clamp_min(kSplit);
  const auto direct = torch::log(0.5 * torch::erfc(upper * (-1.0 / std::sqrt(2.0))));
  // log Φ(z) = -z²/2 - log(-z) - ½ log 2π + log(1 - 1/z² + 3/z⁴ - 15/z⁶ + 105/z⁸) below the split.
  const auto lower = z.clamp_max(kSplit);
  const auto r = 1.0 / (lower * lower);
  const auto series = 1.0 + r * (-1.0 + r * (3.0 + r * (-15.0 + r * 105.0)));
  const auto tail = -0.5 * lower * lower - torch::log(-lower) - kHalfLog2Pi + torch::log(series);
  return torch::where(z < kSplit, tail, direct);
}

torch::Tensor log_one_minus_tanh_squared(const torch::Tensor& u) {
  return 2.0 * (kLog2 - u - torch::softplus(-2.0 * u));
}

torch::Tensor tanh_normal_log_prob(const torch::Tensor& mean, const torch::Tensor& std,
                                   const torch::Tensor& action, double threshold) {
  SMARL_CHECK(threshold > 0.0 && threshold < 1.0, "threshold must lie in (0, 1)");
  const double u_threshold = std::atanh(threshold);
  const double log_one_minus_threshold = std::log1p(-threshold);
  const auto a = action.clamp(-threshold, threshold);
  const auto u = torch::atanh(a);
  const auto z = (u - mean) / std;
  const auto inside = -0.5 * z * z - torch::log(std) - kHalfLog2Pi - log_one_minus_tanh_squared(u);
  const auto below = log_ndtr((-u_threshold - mean) / std) - log_one_minus_threshold;
  const auto above = log_ndtr((mean - u_threshold) / std) - log_one_minus_threshold;
  const auto per_dim =
      torch::where(a <= -threshold, below, torch::where(a >= threshold, above, inside));
  return per_dim.sum(-1);
}

torch::Tensor tanh_normal_entropy(const torch::Tensor& mean, const torch::Tensor& std,
                                  const torch::Tensor& noise) {
  const auto u = mean + std * noise;
  return (0.5 + kHalfLog2Pi + torch::log(std) + log_one_minus_tanh_squared(u)).sum(-1);
}

}  // namespace smarl::models
