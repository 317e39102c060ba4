// HCBF-CRPO (spec/algos.md §3.5): DGPPO's update with the hand-crafted CBF h(x) — the env's own
// cost — in place of the learned Vh. There is no deterministic rollout and no Vh to train; the
// advantage is DGPPO's: Â_l where (h(x') − h(x))/dt + α·h(x) <= 0 for every component, the CBF
// violation otherwise. It takes DGPPO's hyperparameters (lr_Vh and Vh_gnn_layers are unused).
#pragma once

#include "algos/algorithm.h"
#include "algos/dgppo/dgppo_config.h"
#include "algos/on_policy_core.h"
#include "algos/schedule.h"

namespace smarl::algos {

// h(x_0..x_T) of a rollout, [B,T+1,N,H]: the stored costs, then the cost of the final state.
torch::Tensor hand_crafted_barrier(const Rollout& rollout);

class Hcbfcrpo : public Algorithm {
 public:
  Hcbfcrpo(const DgppoConfig& config, const AlgoContext& context);

  Rollout collect(envs::VecEnv& env, const std::vector<uint64_t>& seeds) override;
  core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) override;
  PolicyFn eval_policy(bool stochastic, torch::Generator generator) override;
  torch::Tensor initial_state(int64_t num_envs, int64_t num_agents) const override;
  std::vector<torch::Tensor> parameters() const override { return core_.parameters(); }
  void save(const std::string& dir) const override { core_.save(dir); }
  void load(const std::string& dir) override { core_.load(dir); }

 private:
  DgppoConfig config_;
  OnPolicyCore core_;
  PiecewiseConstantSchedule cbf_weight_;
};

}  // namespace smarl::algos
