// CRPO (Xu et al. 2021, "Constraint-Rectified Policy Optimization") in the multi-agent form of the
// other baselines: the constraint value Vh [N,H] per agent and cost component is InforMARL-Lagr's
// (discounted max-over-time of max(h, 0), fitted by the dec-OCP GAE). Each iteration estimates
// agent i's constraint value J[i,c] as the batch mean of the episode-start target Q_h(x_0)[i,c];
// if max_c J[i,c] > cost_limit + cost_tolerance, agent i's policy step minimises its most violated
// component (A = −Â_h(i, c*)), otherwise it minimises the task cost (A = −Â_l). Both advantages are
// normalised per env row over time, so the two kinds of step have the same scale.
#pragma once

#include "algos/constraint_value.h"
#include "algos/crpo/crpo_config.h"
#include "algos/on_policy_algorithm.h"

namespace smarl::algos {

struct CrpoAdvantage {
  torch::Tensor advantage;  // [B,T,N], larger = better
  torch::Tensor violated;   // [N] bool: the agent takes a constraint step
  torch::Tensor component;  // [N] int64: the component it minimises (argmax_c J[i,c])
};

// normalized_cost_advantage [B,T] (larger = worse), constraint_advantage [B,T,N,H] (normalised,
// larger = worse), constraint_estimate J [N,H], threshold d + η.
CrpoAdvantage crpo_advantage(const torch::Tensor& normalized_cost_advantage,
                             const torch::Tensor& constraint_advantage,
                             const torch::Tensor& constraint_estimate, double threshold);

class Crpo : public OnPolicyAlgorithm {
 public:
  Crpo(const CrpoConfig& config, const AlgoContext& context);

  core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) override;
  std::vector<torch::Tensor> parameters() const override;
  void save(const std::string& dir) const override;
  void load(const std::string& dir) override;

 private:
  CrpoConfig config_;
  ConstraintValue vh_;
};

}  // namespace smarl::algos
