// InforMARL (spec/algos.md §3.2): MAPPO with the graph-transformer actor and global value Vl. The
// stage cost is −reward, plus β·Σ max(h, 0) when the cost penalty is on (the "Penalty" baseline);
// every agent gets the same advantage −Â_l.
#pragma once

#include "algos/algorithm.h"
#include "algos/informarl/informarl_config.h"
#include "algos/on_policy_core.h"
#include "algos/schedule.h"

namespace smarl::algos {

// l_t = −r_t + weight · Σ_agents Σ_components max(h_t, 0): rewards [B,T], costs [B,T,N,H] -> [B,T].
torch::Tensor penalized_stage_cost(const torch::Tensor& rewards, const torch::Tensor& costs,
                                   double weight);

class Informarl : public Algorithm {
 public:
  Informarl(const InformarlConfig& config, const AlgoContext& context);

  Rollout collect(envs::VecEnv& env, const std::vector<uint64_t>& seeds) override;
  core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) override;
  PolicyFn eval_policy(bool stochastic, torch::Generator generator) override;
  torch::Tensor initial_state(int64_t num_envs, int64_t num_agents) const override;
  std::vector<torch::Tensor> parameters() const override { return core_.parameters(); }
  void save(const std::string& dir) const override { core_.save(dir); }
  void load(const std::string& dir) override { core_.load(dir); }

  double cost_weight(int64_t iteration) const { return cost_weight_.value(iteration); }

 private:
  InformarlConfig config_;
  OnPolicyCore core_;
  PiecewiseConstantSchedule cost_weight_;
};

}  // namespace smarl::algos
