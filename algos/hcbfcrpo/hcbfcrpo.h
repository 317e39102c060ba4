// HCBF-CRPO (spec/algos.md §3.5): DGPPO's update with the hand-crafted CBF h(x) — the env's own
// cost — in place of the learned Vh. There is no deterministic rollout and no Vh to train; the
// advantage is DGPPO's: Â_l where (h(x') − h(x))/dt + α·h(x) <= 0 for every component, the CBF
// violation otherwise. It takes DGPPO's hyperparameters (lr_Vh and Vh_gnn_layers are unused).
#pragma once

#include "algos/dgppo/dgppo_config.h"
#include "algos/on_policy_algorithm.h"
#include "algos/schedule.h"

namespace smarl::algos {

// h(x_0..x_T) of a rollout, [B,T+1,N,H]: the stored costs, then the cost of the final state.
torch::Tensor hand_crafted_barrier(const Rollout& rollout);

class Hcbfcrpo : public OnPolicyAlgorithm {
 public:
  Hcbfcrpo(const DgppoConfig& config, const AlgoContext& context);

  core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) override;

 private:
  DgppoConfig config_;
  PiecewiseConstantSchedule cbf_weight_;
};

}  // namespace smarl::algos
