// The part of Algorithm that every on-policy method here shares: rollouts, the evaluation policy
// and the initial recurrent state come from its OnPolicyCore (actor + Vl). A method writes
// update(), and adds its own networks to parameters(), save() and load() when it has any.
#pragma once

#include <string>
#include <vector>

#include "algos/algorithm.h"
#include "algos/on_policy_core.h"

namespace smarl::algos {

class OnPolicyAlgorithm : public Algorithm {
 public:
  void begin_iteration(int64_t iteration) override { core_.begin_iteration(iteration); }
  Rollout collect(envs::VecEnv& env, const std::vector<uint64_t>& seeds) override {
    return core_.collect(env, seeds);
  }
  PolicyFn eval_policy(bool stochastic, torch::Generator generator) override {
    return core_.eval_policy(stochastic, generator);
  }
  torch::Tensor initial_state(int64_t num_envs, int64_t num_agents) const override {
    return core_.initial_state(num_envs, num_agents);
  }
  std::optional<models::PolicyDescription> actor_description() const override {
    return core_.actor_description();
  }
  std::vector<torch::Tensor> parameters() const override { return core_.parameters(); }
  // Every optimiser's current learning rate: actor, Vl, then the method's own (for inspection).
  std::vector<double> learning_rates() const { return core_.learning_rates(); }
  // The policy network (for inspection and the update-wiring tests).
  models::TanhGaussianPolicy& actor() { return core_.actor(); }
  void save(const std::string& dir) const override { core_.save(dir); }
  void load(const std::string& dir) override { core_.load(dir); }

 protected:
  OnPolicyAlgorithm(const OnPolicyConfig& config, const AlgoContext& context)
      : core_(config, context) {}

  OnPolicyCore core_;
};

}  // namespace smarl::algos
