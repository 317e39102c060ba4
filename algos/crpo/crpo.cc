#include "algos/crpo/crpo.h"

#include "algos/advantage.h"
#include "algos/dec_ocp_gae.h"
#include "core/errors.h"

namespace smarl::algos {

CrpoAdvantage crpo_advantage(const torch::Tensor& normalized_cost_advantage,
                             const torch::Tensor& constraint_advantage,
                             const torch::Tensor& constraint_estimate, double threshold) {
  SMARL_CHECK(constraint_advantage.dim() == 4 &&
                  normalized_cost_advantage.sizes() == constraint_advantage.sizes().slice(0, 2) &&
                  constraint_estimate.sizes() == constraint_advantage.sizes().slice(2, 2),
              "expected [B,T], [B,T,N,H] and [N,H], got " << normalized_cost_advantage.sizes()
                                                          << ", " << constraint_advantage.sizes()
                                                          << ", " << constraint_estimate.sizes());
  const int64_t B = constraint_advantage.size(0), T = constraint_advantage.size(1),
                N = constraint_advantage.size(2);
  CrpoAdvantage out;
  auto [worst, component] = constraint_estimate.max(-1);  // [N]
  out.violated = worst.gt(threshold);
  out.component = component;
  const auto index = component.view({1, 1, N, 1}).expand({B, T, N, 1});
  const auto constraint_step = -constraint_advantage.gather(-1, index).squeeze(-1);  // [B,T,N]
  const auto task_step = (-normalized_cost_advantage).unsqueeze(-1).expand({B, T, N});
  out.advantage = torch::where(out.violated.view({1, 1, N}), constraint_step, task_step);
  return out;
}

Crpo::Crpo(const CrpoConfig& config, const AlgoContext& context)
    : OnPolicyAlgorithm(config.common, context),
      config_(config),
      vh_(ConstraintValueConfig{config.Vh_gnn_layers, config.lr_Vh}, core_) {}

core::MetricsRow Crpo::update(const Rollout& rollout, int64_t, envs::VecEnv&) {
  const int64_t T = rollout.steps, B = rollout.num_envs;
  core::MetricsRow row;
  for (int epoch = 0; epoch < config_.common.epoch_ppo; ++epoch) {
    const CostAdvantage cost = core_.cost_advantage(rollout, -rollout.rewards.transpose(0, 1));
    const auto vh = vh_.scan(rollout);  // [B,T+1,N,H]
    const auto qh = compute_dec_ocp_gae(torch::relu(rollout.costs.transpose(0, 1)),
                                        -rollout.rewards.transpose(0, 1), vh, cost.vl,
                                        core_.gae_config())
                        .qh;  // [B,T,N,H]
    const auto a_h = normalize_over_time(qh - vh.narrow(1, 0, T));
    const auto estimate = qh.select(1, 0).mean(0);  // J [N,H]
    core_.average_over_ranks({estimate});            // every rank takes the same branch
    const CrpoAdvantage merged =
        crpo_advantage(cost.normalized, a_h, estimate, config_.cost_limit + config_.cost_tolerance);
    for (const auto& index : core_.minibatches(B, T)) {
      const Rollout mb = rollout.select_envs(index);
      MinibatchSteps steps;  // independent losses: one optimiser step for the three
      core_.add_vl_update(mb, cost.ql.index_select(0, index), steps);
      vh_.add_update(mb, qh.index_select(0, index), steps);
      core_.add_policy_update(mb, merged.advantage.index_select(0, index), steps);
      steps.step(row);
    }
    row.set("crpo/violated_frac", merged.violated.to(torch::kFloat64).mean().item<double>())
        .set("crpo/constraint_max", estimate.max().item<double>());
  }
  core_.check_non_finite_streak();
  vh_.check_non_finite_streak();
  return row;
}

std::vector<torch::Tensor> Crpo::parameters() const {
  auto out = core_.parameters();
  for (const auto& p : vh_.parameters()) out.push_back(p);
  return out;
}

void Crpo::save(const std::string& dir) const {
  core_.save(dir);
  vh_.save(dir);
}

void Crpo::load(const std::string& dir) {
  core_.load(dir);
  vh_.load(dir);
}

}  // namespace smarl::algos
