#include "algos/advantage.h"

#include "core/errors.h"

namespace smarl::algos {

torch::Tensor normalize_over_time(const torch::Tensor& x) {
  SMARL_CHECK(x.dim() >= 2, "normalize_over_time needs [B,T,...], got " << x.sizes());
  const auto mean = x.mean(1, /*keepdim=*/true);
  const auto std = x.std(1, /*unbiased=*/false, /*keepdim=*/true);
  return (x - mean) / (std + 1e-8);
}

CbfAdvantage cbf_advantage(const torch::Tensor& normalized_cost_advantage,
                           const torch::Tensor& barrier, double cbf_weight,
                           const CbfConditionConfig& config) {
  SMARL_CHECK(barrier.dim() == 4, "barrier must be [B,T+1,N,H], got " << barrier.sizes());
  const int64_t B = barrier.size(0), T = barrier.size(1) - 1;
  SMARL_CHECK(normalized_cost_advantage.sizes() == torch::IntArrayRef({B, T}),
              "cost advantage must be [B,T] = [" << B << "," << T << "], got "
                                                 << normalized_cost_advantage.sizes());
  const auto v_t = barrier.narrow(1, 0, T);
  const auto v_next = barrier.narrow(1, 1, T);
  CbfAdvantage out;
  out.cbf_derivative = (v_next - v_t) / config.dt + config.alpha * v_t;  // [B,T,N,H]
  out.is_safe = out.cbf_derivative.le(0).all(-1);                         // [B,T,N]
  const auto cbf_term =
      std::get<0>(torch::relu(out.cbf_derivative + config.cbf_eps).max(-1));  // [B,T,N]
  const auto performance =
      normalized_cost_advantage.unsqueeze(-1) * out.is_safe.to(normalized_cost_advantage.dtype());
  out.advantage = -(performance + cbf_weight * cbf_term);
  out.safe_fraction = out.is_safe.to(torch::kFloat64).mean().item<double>();
  return out;
}

}  // namespace smarl::algos
