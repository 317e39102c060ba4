// The clipped PPO policy loss with an entropy bonus, shared by every algorithm (spec §3.0):
//   ratio = exp(logπ_new − logπ_old), L = mean(max(−ratio·A, −clip(ratio, 1±ε)·A)) − c_ent·mean(H).
#pragma once

#include <torch/torch.h>

namespace smarl::algos {

struct PpoLossConfig {
  double clip_eps = 0.25;
  double entropy_coef = 0.01;
};

struct PpoLoss {
  torch::Tensor loss;            // scalar, differentiable
  double policy_loss = 0.0;      // the clipped surrogate alone
  double clip_frac = 0.0;        // mean of [clipped term > unclipped term]
  double entropy = 0.0;          // mean entropy estimate
  double total_variation = 0.0;  // ½·mean|ratio − 1|
  double log_pi_min = 0.0;       // min of the old log-probs
};

// log_pi_new, log_pi_old, advantage, entropy: the same shape (e.g. [B,T,N]); advantage is
// "larger = better" and carries no gradient; log_pi_old carries none either.
PpoLoss ppo_policy_loss(const torch::Tensor& log_pi_new, const torch::Tensor& log_pi_old,
                        const torch::Tensor& advantage, const torch::Tensor& entropy,
                        const PpoLossConfig& config);

}  // namespace smarl::algos
