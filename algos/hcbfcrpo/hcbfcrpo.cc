#include "algos/hcbfcrpo/hcbfcrpo.h"

#include "algos/advantage.h"
#include "core/errors.h"

namespace smarl::algos {

torch::Tensor hand_crafted_barrier(const Rollout& rollout) {
  SMARL_CHECK(rollout.final_costs.defined(), "the rollout has no final costs h(x_T)");
  return torch::cat({rollout.costs, rollout.final_costs.unsqueeze(0)}).transpose(0, 1);
}

Hcbfcrpo::Hcbfcrpo(const DgppoConfig& config, const AlgoContext& context)
    : OnPolicyAlgorithm(config.common, context),
      config_(config),
      cbf_weight_(make_cbf_weight_schedule(config, context.total_iterations)) {
  if (config.vh_rollout != kDeterministicVhRollout) {
    throw core::ConfigError("algo.vh_rollout",
                            "'" + config.vh_rollout + "': hcbfcrpo has no learned Vh to fit");
  }
}

core::MetricsRow Hcbfcrpo::update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) {
  const int64_t T = rollout.steps, B = rollout.num_envs;
  const CbfConditionConfig cbf{config_.alpha, config_.cbf_eps, env.spec().dt};
  const double weight = cbf_weight_.value(iteration);
  const auto barrier = hand_crafted_barrier(rollout);  // [B,T+1,N,H]
  core::MetricsRow row;
  for (int epoch = 0; epoch < config_.common.epoch_ppo; ++epoch) {
    const CostAdvantage cost = core_.cost_advantage(rollout, -rollout.rewards.transpose(0, 1));
    const CbfAdvantage merged = cbf_advantage(cost.normalized, barrier, weight, cbf);
    for (const auto& index : core_.minibatches(B, T)) {
      const Rollout mb = rollout.select_envs(index);
      MinibatchSteps steps;  // independent losses: one optimiser step for both
      core_.add_vl_update(mb, cost.ql.index_select(0, index), steps);
      core_.add_policy_update(mb, merged.advantage.index_select(0, index), steps);
      steps.step(row);
    }
    row.set("eval/safe_data", merged.safe_fraction);
  }
  row.set("cbf_weight", weight);
  core_.check_non_finite_streak();
  return row;
}

}  // namespace smarl::algos
