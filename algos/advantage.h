// Advantage post-processing shared by the algorithms (spec/algos.md §3.2, §3.4, §6.3-6.5).
#pragma once

#include <torch/torch.h>

namespace smarl::algos {

// (x - mean_t) / (std_t + 1e-8) over the time axis (dim 1) of each env row, separately for any
// trailing axes, with the population std (the reference's per-env-row normalisation).
// x: [B,T,...] -> same shape.
torch::Tensor normalize_over_time(const torch::Tensor& x);

struct CbfConditionConfig {
  double alpha = 10.0;    // class-K gain of the discrete CBF condition
  double cbf_eps = 0.01;  // margin inside max(ḣ + eps, 0)
  double dt = 0.03;       // the env's time step
};

struct CbfAdvantage {
  torch::Tensor advantage;       // [B,T,N] for PPO, larger = better (already negated)
  torch::Tensor is_safe;         // [B,T,N] bool, ḣ <= 0 for every cost component
  torch::Tensor cbf_derivative;  // [B,T,N,H] ḣ = (V_{t+1} - V_t)/dt + α·V_t
  double safe_fraction = 0.0;    // mean of is_safe (logged as safe_data)
};

// DGPPO / HCBF-CRPO advantage (spec §3.4 steps 5-7):
//   A(t,i) = −( is_safe(t,i) · Â_l(t) + w_cbf · max_c max(ḣ(t,i,c) + eps, 0) )
// normalized_cost_advantage [B,T]: Â_l, already normalised per env row (not negated);
// barrier [B,T+1,N,H]: the CBF values V_h(x_0..x_T) (learned Vh, or the hand-crafted h(x)).
CbfAdvantage cbf_advantage(const torch::Tensor& normalized_cost_advantage,
                           const torch::Tensor& barrier, double cbf_weight,
                           const CbfConditionConfig& config);

}  // namespace smarl::algos
