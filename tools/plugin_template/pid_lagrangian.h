// PID-Lagrangian PPO (Stooke, Achiam and Abbeel, "Responsive Safety in Reinforcement Learning by
// PID Lagrangian Methods", ICML 2020) on smarl's GNN actor: PPO on the Lagrangian advantage
//   A(t,i) = (−Â_l(t) − λ·mean_c Â_c(t,i,c)) / (1 + λ)
// where Â_c is the advantage of the per-agent cost c_t(i,c) = 1[h_c(x_t)_i > 0] under a cost
// critic Vc (a discounted sum, unlike InforMARL-Lagr's max-over-time Vh), and one multiplier λ is
// set each iteration by a PID controller on the measured episode cost J against a cost limit d
// (InforMARL-Lagr: gradient ascent per agent and component, target 0). The 1/(1+λ) keeps the
// advantage's scale when λ grows.
#pragma once

#include <torch/torch.h>

#include "algos/constraint_value.h"
#include "algos/on_policy_algorithm.h"
#include "pid_lagrangian_config.h"

namespace smarl_plugin {

// The controller's state between iterations.
struct PidState {
  double integral = 0.0;       // I, kept >= 0
  double previous_cost = 0.0;  // J of the previous iteration (0 before the first)
  double multiplier = 0.0;     // λ
};

// One PID step: the new state after measuring episode cost `cost` (J).
PidState pid_step(const PidState& state, double cost, const PidLagrangianConfig& config);

// J: unsafe steps per agent per episode. costs [T,B,N,H] -> mean over b, i of Σ_t 1[max_c > 0].
double episode_cost(const torch::Tensor& costs);

class PidLagrangian : public smarl::algos::OnPolicyAlgorithm {
 public:
  PidLagrangian(const PidLagrangianConfig& config, const smarl::algos::AlgoContext& context);

  smarl::core::MetricsRow update(const smarl::algos::Rollout& rollout, int64_t iteration,
                                 smarl::envs::VecEnv& env) override;
  std::vector<torch::Tensor> parameters() const override;
  void save(const std::string& dir) const override;
  void load(const std::string& dir) override;

  const PidState& pid() const { return pid_; }

 private:
  PidLagrangianConfig config_;
  smarl::algos::ConstraintValue vc_;
  PidState pid_;
};

}  // namespace smarl_plugin
