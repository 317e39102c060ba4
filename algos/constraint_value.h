// A per-agent constraint value with its own recurrence and optimiser (the Vh of InforMARL-Lagr,
// spec/algos.md §3.3, also used by CRPO): agent embeddings with the agent mean appended
// (use_global_info), a head MLP, its own RNN scanned over the episode from a zero state, and one
// output per cost component. Fitted with ½·MSE on the chunked, zero-initialised re-evaluation.
#pragma once

#include <memory>
#include <string>

#include <torch/torch.h>

#include "algos/minibatch_steps.h"
#include "algos/network_optimizer.h"
#include "algos/on_policy_core.h"
#include "core/metrics.h"
#include "models/agent_value_net.h"

namespace smarl::algos {

struct ConstraintValueConfig {
  int gnn_layers = 1;
  double lr = 1e-3;
};

class ConstraintValue {
 public:
  ConstraintValue(const ConstraintValueConfig& config, OnPolicyCore& core);

  // V_h(x_0..x_T) from a zero state over the whole episode: [B,T+1,N,H] (batch-major, CPU).
  torch::Tensor scan(const Rollout& rollout);
  // One gradient step of ½·mean (V_h − target)² on a minibatch; target [B_mb,T,N,H]. Logs
  // Vh/{loss, grad_norm, has_nan, max_target, min_target}.
  void update(const Rollout& minibatch, const torch::Tensor& target, core::MetricsRow& row);
  // The same up to the backward pass, stepped by steps.step(row) (algos/minibatch_steps.h).
  void add_update(const Rollout& minibatch, const torch::Tensor& target, MinibatchSteps& steps);

  std::vector<torch::Tensor> parameters() const { return net_->parameters(); }
  // Vh.pt and Vh_optimizer.pt in `dir`.
  void save(const std::string& dir) const;
  void load(const std::string& dir);
  // Throws after too many consecutive non-finite updates.
  void check_non_finite_streak() const;

 private:
  OnPolicyCore& core_;
  models::AgentValueNet net_{nullptr};
  std::unique_ptr<NetworkOptimizer> optimizer_;
};

}  // namespace smarl::algos
