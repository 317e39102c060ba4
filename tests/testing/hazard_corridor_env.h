// A tiny VecEnv with an unsafe region between each agent and its goal, for the safety learning
// test: one agent per env on a line, x' = x + 0.1·clamp(a, −1, 1), starting at x ∈ [−1.1, −0.9]
// (from the reset seed), goal at x = 1, reward −0.1·|x − 1| of the pre-step state, and cost
// h(x) = 0.2 − |x| (> 0, unsafe, inside the hazard |x| < 0.2). The unconstrained optimum drives
// straight through the hazard (12 of 32 steps to reach it); the safe optimum waits just before
// it, at x = −0.2, which still beats staying at the start (reward −0.12 against −0.2 per step).
// Node feature: x. Goal rate: |x − 1| within 0.1 (kReward) or 0.05 (kAgent).
#pragma once

#include <vector>

#include "envs/vec_env.h"

namespace smarl::testing {

class HazardCorridorEnv : public envs::VecEnv {
 public:
  static constexpr int kSteps = 32;

  explicit HazardCorridorEnv(int num_envs) : num_envs_(num_envs) {
    spec_.id = "HazardCorridor";
    spec_.num_agents = 1;
    spec_.num_nodes = 1;
    spec_.num_slots = 1;
    spec_.node_dim = 1;
    spec_.edge_dim = 1;
    spec_.action_dim = 1;
    spec_.num_costs = 1;
    spec_.max_steps = kSteps;
    spec_.dt = 0.1f;
    spec_.cost_names = {"hazard"};
    x_ = torch::zeros({num_envs, 1});
  }

  const envs::EnvSpec& spec() const override { return spec_; }
  int num_envs() const override { return num_envs_; }

  core::GraphBatch reset(const std::vector<uint64_t>& seeds) override {
    for (int b = 0; b < num_envs_; ++b) {
      x_[b][0] = -1.1 + 0.2 * static_cast<double>(seeds[b] % 1001) / 1000.0;
    }
    return graph();
  }

  envs::StepResult step(const torch::Tensor& actions) override {
    envs::StepResult result;
    result.reward = -0.1 * (x_ - 1.0).abs().sum(1);
    result.cost = cost();
    x_ = x_ + 0.1 * actions.clamp(-1, 1).select(2, 0);
    result.graph = graph();
    result.done = torch::zeros({num_envs_}, torch::kBool);
    return result;
  }

  torch::Tensor cost() const override { return (0.2 - x_.abs()).clamp(-1, 1).unsqueeze(-1); }
  torch::Tensor goal_rate(envs::GoalRadius radius) const override {  // [B] float64
    const double within = radius == envs::GoalRadius::kReward ? 0.1 : 0.05;
    return (x_ - 1.0).abs().le(within).to(torch::kFloat64).mean(1);
  }
  envs::Frame render_frame(int) const override { return envs::Frame{1, 1, {0, 0, 0}}; }

 private:
  core::GraphBatch graph() const {
    core::GraphBatch g = core::GraphBatch::zeros({num_envs_, 1, 1, 1, 1, 1});
    g.nodes.select(2, 0).copy_(x_);
    g.node_type.fill_(static_cast<int64_t>(core::NodeType::kAgent));
    return g;
  }

  int num_envs_;
  envs::EnvSpec spec_;
  torch::Tensor x_;  // [B,1]
};

}  // namespace smarl::testing
