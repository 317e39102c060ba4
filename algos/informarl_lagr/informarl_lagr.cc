#include "algos/informarl_lagr/informarl_lagr.h"

#include "algos/advantage.h"
#include "algos/dec_ocp_gae.h"
#include "core/errors.h"

namespace smarl::algos {

torch::Tensor lagrangian_advantage(const torch::Tensor& normalized_cost_advantage,
                                   const torch::Tensor& constraint_advantage,
                                   const torch::Tensor& multipliers) {
  SMARL_CHECK(constraint_advantage.dim() == 4 &&
                  normalized_cost_advantage.sizes() == constraint_advantage.sizes().slice(0, 2) &&
                  multipliers.sizes() == constraint_advantage.sizes().slice(2, 2),
              "expected [B,T], [B,T,N,H] and [N,H], got " << normalized_cost_advantage.sizes()
                                                          << ", " << constraint_advantage.sizes()
                                                          << ", " << multipliers.sizes());
  return -normalized_cost_advantage.unsqueeze(-1) - (multipliers * constraint_advantage).mean(-1);
}

torch::Tensor lagrange_ascent(const torch::Tensor& constraint_value, const torch::Tensor& ratio,
                              const torch::Tensor& constraint_advantage, double gamma) {
  SMARL_CHECK(constraint_value.sizes() == constraint_advantage.sizes() &&
                  ratio.sizes() == constraint_value.sizes().slice(0, 3),
              "expected V_h and Â_h [B,T,N,H] and ratio [B,T,N], got "
                  << constraint_value.sizes() << ", " << constraint_advantage.sizes() << ", "
                  << ratio.sizes());
  return ((1.0 - gamma) * constraint_value + ratio.unsqueeze(-1) * constraint_advantage)
      .mean(torch::IntArrayRef{0, 1});
}

torch::Tensor lagrange_multiplier_step(const torch::Tensor& multipliers, const torch::Tensor& ascent,
                                       double lr) {
  SMARL_CHECK(multipliers.sizes() == ascent.sizes(),
              "expected multipliers and ascent of one shape [N,H], got " << multipliers.sizes() << ", "
                                                                           << ascent.sizes());
  return torch::relu(multipliers + lr * ascent);
}

InformarlLagr::InformarlLagr(const InformarlLagrConfig& config, const AlgoContext& context)
    : OnPolicyAlgorithm(config.common, context),
      config_(config),
      vh_(ConstraintValueConfig{config.Vh_gnn_layers, config.lr_Vh}, core_),
      multipliers_(torch::full({context.env.num_agents, context.env.num_costs}, config.lagr_init)) {
}

core::MetricsRow InformarlLagr::update(const Rollout& rollout, int64_t, envs::VecEnv&) {
  const int64_t T = rollout.steps, B = rollout.num_envs;
  SMARL_CHECK(rollout.costs.size(2) == multipliers_.size(0),
              "InforMARL-Lagr has multipliers for "
                  << multipliers_.size(0) << " agents, the rollout " << rollout.costs.size(2));
  core::MetricsRow row;
  for (int epoch = 0; epoch < config_.common.epoch_ppo; ++epoch) {
    const CostAdvantage cost = core_.cost_advantage(rollout, -rollout.rewards.transpose(0, 1));
    const auto vh = vh_.scan(rollout);  // [B,T+1,N,H]
    const auto positive_costs = torch::relu(rollout.costs.transpose(0, 1));
    const auto qh = compute_dec_ocp_gae(positive_costs, -rollout.rewards.transpose(0, 1), vh,
                                        cost.vl, core_.gae_config())
                        .qh;  // [B,T,N,H]
    const auto vh_t = vh.narrow(1, 0, T);
    const auto a_h = normalize_over_time(qh - vh_t);
    for (const auto& index : core_.minibatches(B, T)) {
      const Rollout mb = rollout.select_envs(index);
      const auto a_h_mb = a_h.index_select(0, index);
      MinibatchSteps steps;  // independent losses: one optimiser step for the three
      core_.add_vl_update(mb, cost.ql.index_select(0, index), steps);
      vh_.add_update(mb, qh.index_select(0, index), steps);
      core_.add_policy_update(
          mb, lagrangian_advantage(cost.normalized.index_select(0, index), a_h_mb, multipliers_),
          steps);
      steps.step(row);
      // The multipliers with the just-updated policy's full-episode ratio.
      const auto ratio =
          (core_.full_episode_log_probs(mb) - mb.log_probs.transpose(0, 1)).exp();  // [B_mb,T,N]
      // The mean ascent over the ranks' minibatches, so every rank keeps the same multipliers.
      const auto ascent =
          lagrange_ascent(vh_t.index_select(0, index), ratio, a_h_mb, config_.common.gamma).detach();
      core_.average_over_ranks({ascent});
      multipliers_ = lagrange_multiplier_step(multipliers_, ascent, config_.lr_lagr);
    }
  }
  row.set("policy/lagr_mean", multipliers_.mean().item<double>());
  core_.check_non_finite_streak();
  vh_.check_non_finite_streak();
  return row;
}

std::vector<torch::Tensor> InformarlLagr::parameters() const {
  auto out = core_.parameters();
  for (const auto& p : vh_.parameters()) out.push_back(p);
  return out;
}

void InformarlLagr::save(const std::string& dir) const {
  core_.save(dir);
  vh_.save(dir);
  torch::save(multipliers_, dir + "/lagrange_multipliers.pt");
}

void InformarlLagr::load(const std::string& dir) {
  core_.load(dir);
  vh_.load(dir);
  require_checkpoint_files(dir, {"lagrange_multipliers.pt"});
  torch::Tensor loaded;
  torch::load(loaded, dir + "/lagrange_multipliers.pt");
  if (loaded.sizes() != multipliers_.sizes()) {
    throw core::CheckpointError(dir + ": Lagrange multipliers have another shape than this run's");
  }
  multipliers_ = loaded;
}

}  // namespace smarl::algos
