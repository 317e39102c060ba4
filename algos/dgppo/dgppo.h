// DGPPO (spec/algos.md §3.4): PPO whose advantage is the normalised cost advantage where the
// learned discrete graph CBF Vh satisfies (Vh(x') − Vh(x))/dt + α·Vh(x) ≤ 0 for every cost
// component, and the CBF violation otherwise. Vh is fitted on deterministic rollouts to the
// max-backup targets of the dec-OCP GAE, and reads the actor's hidden state as its GRU carry.
#pragma once

#include <memory>

#include "algos/dgppo/dgppo_config.h"
#include "algos/on_policy_algorithm.h"
#include "algos/schedule.h"
#include "models/agent_value_net.h"

namespace smarl::algos {

class Dgppo : public OnPolicyAlgorithm {
 public:
  Dgppo(const DgppoConfig& config, const AlgoContext& context);

  core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) override;
  int64_t extra_rollouts_per_update() const override;
  std::vector<torch::Tensor> parameters() const override;
  void save(const std::string& dir) const override;
  void load(const std::string& dir) override;

  // Vh(x_0..x_T) [B,T+1,N,H] of a rollout whose stored actor states are `rnn_states`; the final
  // value uses the actor's state update on x_T from the state stored at T−1 (the reference's
  // off-by-one for stochastic rollouts; exactly s_T for post-step states).
  torch::Tensor barrier_values(const Rollout& rollout);
  double cbf_weight(int64_t iteration) const { return cbf_weight_.value(iteration); }
  // The learned graph CBF Vh (for inspection and the update-wiring tests).
  models::AgentValueNet& constraint_value_net() { return vh_; }

 private:
  // Vh's GRU carry [...,N,W] from actor states [...,N,L,C,W']: the stream that reads the graph.
  torch::Tensor vh_carry(const torch::Tensor& actor_state);
  // One Vh gradient step on a minibatch of the deterministic rollout against its targets
  // qh_det_mb [B_mb,T,N,H]; logs the loss, the gradient norm and a skipped step.
  // ½·MSE of Vh on the deterministic minibatch up to its backward pass; logs Vh/{loss_Vh,
  // grad_Vh_norm, grad_Vh_has_nan} once stepped.
  void add_vh_update(const Rollout& det_mb, const torch::Tensor& qh_det_mb, MinibatchSteps& steps);

  DgppoConfig config_;
  models::AgentValueNet vh_{nullptr};
  std::unique_ptr<NetworkOptimizer> vh_optimizer_;
  PiecewiseConstantSchedule cbf_weight_;
  uint64_t det_rollouts_ = 0;  // counts deterministic rollouts (their reset seeds)
};

}  // namespace smarl::algos
