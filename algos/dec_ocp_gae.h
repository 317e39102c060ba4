// The reference's decentralised OCP GAE (compute_dec_ocp_gae, spec/algos.md §3.1), batched over envs.
//
// For the constraint value the k-step target is the max-backup
//   Gh^(k)(t)[i,c] = max(h_t[i,c], (1-γ)·m_t(i) + γ·Gh^(k-1)(t+1)[i,c]),   m_t(i) = max_c h_t[i,c],
// and for the stage cost the usual Gl^(k)(t) = l_t + γ·Gl^(k-1)(t+1); both bootstrap on the value
// networks (Gh^(0) = Vh, Gl^(0) = Vl) and are λ-averaged over the truncated horizon n = T - t:
//   Q(t) = (1-λ)·Σ_{k=1}^{n-1} λ^{k-1}·G^(k)(t) + λ^{n-1}·G^(n)(t).
// The max does not commute with the λ-average, so Qh keeps one row per bootstrap time (O(T²)).
// There are no terminals: every episode is truncated and bootstrapped at x_T.
#pragma once

#include <torch/torch.h>

namespace smarl::algos {

struct GaeConfig {
  double gamma = 0.99;
  double lambda = 0.95;
};

struct DecOcpTargets {
  torch::Tensor qh;  // [B,T,N,H] constraint-value targets
  torch::Tensor ql;  // [B,T] stage-cost value targets (λ-returns)
};

// The stage-cost part alone (what InforMARL needs): the λ-return Ql [B,T] of stage_cost [B,T]
// bootstrapped on vl [B,T+1], with the O(T) recursion Ql(t) = l_t + γ[(1−λ)Vl(t+1) + λQl(t+1)].
torch::Tensor compute_lambda_return(const torch::Tensor& stage_cost, const torch::Tensor& vl,
                                    const GaeConfig& config);

// costs      [B,T,N,H]  h(x_t) per agent and cost component
// stage_cost [B,T]      l_t, the cost to minimise (−reward, plus any penalty)
// vh         [B,T+1,N,H] constraint values of x_0..x_T
// vl         [B,T+1]    stage-cost values of x_0..x_T
DecOcpTargets compute_dec_ocp_gae(const torch::Tensor& costs, const torch::Tensor& stage_cost,
                                  const torch::Tensor& vh, const torch::Tensor& vl,
                                  const GaeConfig& config);

}  // namespace smarl::algos
