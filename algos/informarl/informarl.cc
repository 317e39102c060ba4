#include "algos/informarl/informarl.h"

#include "core/errors.h"

namespace smarl::algos {

torch::Tensor penalized_stage_cost(const torch::Tensor& rewards, const torch::Tensor& costs,
                                   double weight) {
  SMARL_CHECK(costs.dim() == 4 && rewards.sizes() == costs.sizes().slice(0, 2),
              "rewards [B,T] and costs [B,T,N,H] expected, got " << rewards.sizes() << " and "
                                                                 << costs.sizes());
  auto stage_cost = -rewards;
  if (weight != 0.0) stage_cost = stage_cost + weight * torch::relu(costs).sum({2, 3});
  return stage_cost;
}

namespace {
PiecewiseConstantSchedule make_cost_schedule(const InformarlConfig& config, int64_t total) {
  return config.cost_schedule
             ? PiecewiseConstantSchedule::half_and_three_quarters(config.cost_weight, total, 5.0)
             : PiecewiseConstantSchedule(config.cost_weight);
}
}  // namespace

Informarl::Informarl(const InformarlConfig& config, const AlgoContext& context)
    : OnPolicyAlgorithm(config.common, context),
      config_(config),
      cost_weight_(make_cost_schedule(config, context.total_iterations)) {}

core::MetricsRow Informarl::update(const Rollout& rollout, int64_t iteration, envs::VecEnv&) {
  const int64_t T = rollout.steps, B = rollout.num_envs, N = rollout.costs.size(2);
  const double weight = cost_weight_.value(iteration);
  core::MetricsRow row;
  for (int epoch = 0; epoch < config_.common.epoch_ppo; ++epoch) {
    const auto stage_cost = penalized_stage_cost(rollout.rewards.transpose(0, 1),
                                                 rollout.costs.transpose(0, 1), weight);
    const CostAdvantage cost = core_.cost_advantage(rollout, stage_cost);
    const auto advantage = (-cost.normalized).unsqueeze(-1).expand({B, T, N});  // [B,T,N]
    for (const auto& index : core_.minibatches(B, T)) {
      const Rollout mb = rollout.select_envs(index);
      MinibatchSteps steps;  // independent losses: one optimiser step for both
      core_.add_vl_update(mb, cost.ql.index_select(0, index), steps);
      core_.add_policy_update(mb, advantage.index_select(0, index), steps);
      steps.step(row);
    }
  }
  row.set("cost_weight", weight);
  core_.check_non_finite_streak();
  return row;
}

}  // namespace smarl::algos
