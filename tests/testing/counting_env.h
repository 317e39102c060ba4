// A tiny deterministic VecEnv for algorithm tests: N agents on a line, x_{t+1} = x_t + a_t, with
// reward −Σ_i x_t(i) and cost x_t(i) − 0.5 of the pre-step state. Env b starts at x = seed_b / 10
// (every agent i at seed_b / 10 + i). Graph: one node per agent, feature x, one masked slot.
// Goal: x = 0 with radius 0.5 (kReward) or 1 (kAgent): goal_rate is the share of agents with |x|
// within it; each agent's goal distance is |x|.
// resets() counts the episodes started (calls of reset).
#pragma once

#include "envs/vec_env.h"

namespace smarl::testing {

class CountingEnv : public envs::VecEnv {
 public:
  CountingEnv(int num_envs, int num_agents, int max_steps) : num_envs_(num_envs) {
    spec_.id = "Counting";
    spec_.num_agents = num_agents;
    spec_.num_nodes = num_agents;
    spec_.num_slots = 1;
    spec_.node_dim = 1;
    spec_.edge_dim = 1;
    spec_.action_dim = 1;
    spec_.num_costs = 1;
    spec_.max_steps = max_steps;
    spec_.dt = 0.1f;
    spec_.cost_names = {"position"};
    x_ = torch::zeros({num_envs, num_agents});
  }

  const envs::EnvSpec& spec() const override { return spec_; }
  int num_envs() const override { return num_envs_; }

  core::GraphBatch reset(const std::vector<uint64_t>& seeds) override {
    ++resets_;
    for (int b = 0; b < num_envs_; ++b) {
      for (int i = 0; i < spec_.num_agents; ++i) x_[b][i] = static_cast<double>(seeds[b]) / 10 + i;
    }
    return graph();
  }

  envs::StepResult step(const torch::Tensor& actions) override {
    envs::StepResult result;
    result.reward = -x_.sum(1);
    result.cost = cost();
    x_ = x_ + actions.clamp(-1, 1).select(2, 0);
    result.graph = graph();
    result.done = torch::zeros({num_envs_}, torch::kBool);
    return result;
  }

  torch::Tensor cost() const override { return (x_ - 0.5).unsqueeze(-1); }
  torch::Tensor goal_rate(envs::GoalRadius radius) const override {  // [B] float64
    return x_.abs().le(radius == envs::GoalRadius::kReward ? 0.5 : 1.0).to(torch::kFloat64).mean(1);
  }

  torch::Tensor agent_goal_distance() const override { return x_.abs().to(torch::kFloat32); }

  envs::Frame render_frame(int) const override { return envs::Frame{1, 1, {0, 0, 0}}; }
  int resets() const { return resets_; }

 private:
  core::GraphBatch graph() const {
    core::GraphBatch g = core::GraphBatch::zeros(
        {num_envs_, spec_.num_nodes, spec_.num_agents, 1, 1, 1});
    g.nodes.select(2, 0).copy_(x_);
    g.node_type.fill_(static_cast<int64_t>(core::NodeType::kAgent));
    return g;
  }

  int num_envs_;
  int resets_ = 0;
  envs::EnvSpec spec_;
  torch::Tensor x_;  // [B,N]
};

}  // namespace smarl::testing
