// InforMARL (spec/algos.md §3.2): MAPPO with the graph-transformer actor and global value Vl. The
// stage cost is −reward, plus β·Σ max(h, 0) when the cost penalty is on (the "Penalty" baseline);
// every agent gets the same advantage −Â_l.
#pragma once

#include "algos/informarl/informarl_config.h"
#include "algos/on_policy_algorithm.h"
#include "algos/schedule.h"

namespace smarl::algos {

// l_t = −r_t + weight · Σ_agents Σ_components max(h_t, 0): rewards [B,T], costs [B,T,N,H] -> [B,T].
torch::Tensor penalized_stage_cost(const torch::Tensor& rewards, const torch::Tensor& costs,
                                   double weight);

class Informarl : public OnPolicyAlgorithm {
 public:
  Informarl(const InformarlConfig& config, const AlgoContext& context);

  core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) override;

  double cost_weight(int64_t iteration) const { return cost_weight_.value(iteration); }

 private:
  InformarlConfig config_;
  PiecewiseConstantSchedule cost_weight_;
};

}  // namespace smarl::algos
