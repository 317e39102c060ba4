#include "algos/dec_ocp_gae.h"

#include <cmath>

#include "core/errors.h"

namespace smarl::algos {

torch::Tensor compute_lambda_return(const torch::Tensor& stage_cost, const torch::Tensor& vl,
                                    const GaeConfig& config) {
  SMARL_CHECK(stage_cost.dim() == 2, "stage_cost must be [B,T], got " << stage_cost.sizes());
  const int64_t B = stage_cost.size(0), T = stage_cost.size(1);
  SMARL_CHECK(vl.sizes() == torch::IntArrayRef({B, T + 1}), "vl must be [B,T+1], got " << vl.sizes());
  torch::NoGradGuard no_grad;
  const double gamma = config.gamma, lambda = config.lambda;
  torch::Tensor ql = torch::empty({B, T}, stage_cost.options());
  torch::Tensor next = stage_cost.select(1, T - 1) + gamma * vl.select(1, T);
  ql.select(1, T - 1).copy_(next);
  for (int64_t t = T - 2; t >= 0; --t) {
    next = stage_cost.select(1, t) +
           gamma * ((1.0 - lambda) * vl.select(1, t + 1) + lambda * next);
    ql.select(1, t).copy_(next);
  }
  return ql;
}

DecOcpTargets compute_dec_ocp_gae(const torch::Tensor& costs, const torch::Tensor& stage_cost,
                                  const torch::Tensor& vh, const torch::Tensor& vl,
                                  const GaeConfig& config) {
  SMARL_CHECK(costs.dim() == 4, "costs must be [B,T,N,H], got " << costs.sizes());
  const int64_t B = costs.size(0), T = costs.size(1), N = costs.size(2), H = costs.size(3);
  SMARL_CHECK(stage_cost.sizes() == torch::IntArrayRef({B, T}),
              "stage_cost must be [B,T], got " << stage_cost.sizes());
  SMARL_CHECK(vh.sizes() == torch::IntArrayRef({B, T + 1, N, H}),
              "vh must be [B,T+1,N,H], got " << vh.sizes());
  SMARL_CHECK(vl.sizes() == torch::IntArrayRef({B, T + 1}), "vl must be [B,T+1], got " << vl.sizes());
  torch::NoGradGuard no_grad;
  const double gamma = config.gamma, lambda = config.lambda;

  const torch::Tensor ql = compute_lambda_return(stage_cost, vl, config);

  // Constraint value: rows[:, j] is the running k-step target bootstrapped at time T - j.
  torch::Tensor qh = torch::empty({B, T, N, H}, costs.options());
  torch::Tensor rows = torch::empty({B, T + 1, N, H}, vh.options());
  rows.select(1, 0).copy_(vh.select(1, T));
  const auto weight_options = torch::TensorOptions().dtype(costs.scalar_type()).device(costs.device());
  for (int64_t ii = 0; ii < T; ++ii) {
    const int64_t t = T - 1 - ii;
    const torch::Tensor h_t = costs.select(1, t).unsqueeze(1);                          // [B,1,N,H]
    const torch::Tensor m_t = std::get<0>(h_t.max(-1, /*keepdim=*/true));              // [B,1,N,1]
    torch::Tensor active = rows.narrow(1, 0, ii + 1);                                   // [B,ii+1,N,H]
    active.copy_(torch::maximum(h_t, (1.0 - gamma) * m_t + gamma * active));
    // Row 0 has taken n = ii + 1 backups (weight λ^{n-1}); row j >= 1 has taken ii + 1 - j
    // (weight (1-λ)·λ^{ii-j}).
    std::vector<double> weights(ii + 1);
    weights[0] = std::pow(lambda, static_cast<double>(ii));
    for (int64_t j = 1; j <= ii; ++j) weights[j] = (1.0 - lambda) * std::pow(lambda, ii - j);
    const torch::Tensor w =
        torch::tensor(weights, torch::TensorOptions().dtype(torch::kFloat64)).to(weight_options);
    qh.select(1, t).copy_((active * w.view({1, ii + 1, 1, 1})).sum(1));
    rows.select(1, ii + 1).copy_(vh.select(1, t));  // bootstraps the targets of t - 1
  }
  return {qh, ql};
}

}  // namespace smarl::algos
