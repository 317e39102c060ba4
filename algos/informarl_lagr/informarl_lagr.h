// InforMARL-Lagrangian (MAPPO-L, spec/algos.md §3.3): the constraint value Vh is the discounted
// max-over-time of the positive cost (the dec-OCP GAE on max(h, 0)), and the policy advantage
// subtracts the multiplier-weighted, per-(env, agent, component) normalised constraint advantage.
// The multipliers λ [N,H] rise by projected gradient ascent after each policy step; there is no
// cost limit (the target is 0).
#pragma once

#include "algos/constraint_value.h"
#include "algos/informarl_lagr/informarl_lagr_config.h"
#include "algos/on_policy_algorithm.h"

namespace smarl::algos {

// A(t,i) = −Â_l(t) − mean_c λ[i,c]·Â_h(t,i,c), larger = better.
// normalized_cost_advantage [B,T] (larger = worse), constraint_advantage [B,T,N,H] (normalised),
// multipliers [N,H] -> [B,T,N].
torch::Tensor lagrangian_advantage(const torch::Tensor& normalized_cost_advantage,
                                   const torch::Tensor& constraint_advantage,
                                   const torch::Tensor& multipliers);

// The ascent direction of the multipliers: mean_{b,t}((1−γ)·V_h(t,i,c) + ratio(t,i)·Â_h(t,i,c)).
// constraint_value [B,T,N,H] (before the update), ratio [B,T,N], constraint_advantage [B,T,N,H]
// -> [N,H].
torch::Tensor lagrange_ascent(const torch::Tensor& constraint_value, const torch::Tensor& ratio,
                              const torch::Tensor& constraint_advantage, double gamma);

// λ ← max(0, λ + lr · ascent), with ascent = lagrange_ascent(...) (averaged over the ranks).
// multipliers [N,H], ascent [N,H] -> [N,H].
torch::Tensor lagrange_multiplier_step(const torch::Tensor& multipliers, const torch::Tensor& ascent,
                                       double lr);

class InformarlLagr : public OnPolicyAlgorithm {
 public:
  InformarlLagr(const InformarlLagrConfig& config, const AlgoContext& context);

  core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) override;
  std::vector<torch::Tensor> parameters() const override;
  void save(const std::string& dir) const override;
  void load(const std::string& dir) override;

  const torch::Tensor& multipliers() const { return multipliers_; }  // [N,H]

 private:
  InformarlLagrConfig config_;
  ConstraintValue vh_;
  torch::Tensor multipliers_;
};

}  // namespace smarl::algos
