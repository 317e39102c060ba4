#include "pid_lagrangian.h"

#include <algorithm>

#include "algos/advantage.h"
#include "algos/dec_ocp_gae.h"
#include "algos/informarl_lagr/informarl_lagr.h"
#include "core/atomic_file.h"
#include "core/errors.h"

namespace smarl_plugin {

namespace algos = smarl::algos;
namespace core = smarl::core;

PidState pid_step(const PidState& state, double cost, const PidLagrangianConfig& config) {
  PidState next;
  const double error = cost - config.cost_limit;
  next.integral = std::max(0.0, state.integral + error);
  const double derivative = std::max(0.0, cost - state.previous_cost);
  next.multiplier =
      std::max(0.0, config.kp * error + config.ki * next.integral + config.kd * derivative);
  next.previous_cost = cost;
  return next;
}

double episode_cost(const torch::Tensor& costs) {
  SMARL_CHECK(costs.dim() == 4, "costs must be [T,B,N,H], got " << costs.sizes());
  const auto unsafe = std::get<0>(costs.max(-1)) > 0;  // [T,B,N]
  return unsafe.to(torch::kFloat64).sum(0).mean().item<double>();
}

PidLagrangian::PidLagrangian(const PidLagrangianConfig& config,
                             const algos::AlgoContext& context)
    : OnPolicyAlgorithm(config.common, context),
      config_(config),
      vc_(algos::ConstraintValueConfig{config.Vc_gnn_layers, config.lr_Vc}, core_) {}

core::MetricsRow PidLagrangian::update(const algos::Rollout& rollout, int64_t,
                                       smarl::envs::VecEnv&) {
  const int64_t T = rollout.steps, B = rollout.num_envs;
  core::MetricsRow row;
  // The multiplier first, from this rollout's J (averaged over the ranks of a data-parallel run,
  // so that every rank keeps the same λ).
  auto measured = torch::tensor({episode_cost(rollout.costs)}, torch::kFloat64);
  core_.average_over_ranks({measured});
  const double cost = measured.item<double>();
  pid_ = pid_step(pid_, cost, config_);
  const double lambda = pid_.multiplier;

  const auto unsafe = (rollout.costs.transpose(0, 1) > 0).to(torch::kFloat32);  // [B,T,N,H]
  const int64_t N = unsafe.size(2), H = unsafe.size(3);
  const auto multipliers = torch::full({N, H}, lambda);
  for (int epoch = 0; epoch < config_.common.epoch_ppo; ++epoch) {
    const algos::CostAdvantage task = core_.cost_advantage(rollout, -rollout.rewards.transpose(0, 1));
    const auto vc = vc_.scan(rollout);  // [B,T+1,N,H]
    // λ-returns of each (agent, component) cost row: [B,T,N,H] as B·N·H rows of T steps.
    const auto rows = [&](const torch::Tensor& x, int64_t steps) {
      return x.permute({0, 2, 3, 1}).reshape({B * N * H, steps});
    };
    const auto qc = algos::compute_lambda_return(rows(unsafe, T), rows(vc, T + 1),
                                                 core_.gae_config())
                        .reshape({B, N, H, T})
                        .permute({0, 3, 1, 2})
                        .contiguous();  // [B,T,N,H]
    const auto a_c = algos::normalize_over_time(qc - vc.narrow(1, 0, T));
    for (const auto& index : core_.minibatches(B, T)) {
      const algos::Rollout mb = rollout.select_envs(index);
      core_.update_vl(mb, task.ql.index_select(0, index), row);
      vc_.update(mb, qc.index_select(0, index), row);
      const auto advantage = algos::lagrangian_advantage(task.normalized.index_select(0, index),
                                                         a_c.index_select(0, index), multipliers) /
                             (1.0 + lambda);
      core_.update_policy(mb, advantage, row);
    }
  }
  row.set("pid/episode_cost", cost);
  row.set("pid/lambda", lambda);
  row.set("pid/integral", pid_.integral);
  core_.check_non_finite_streak();
  vc_.check_non_finite_streak();
  return row;
}

std::vector<torch::Tensor> PidLagrangian::parameters() const {
  auto out = core_.parameters();
  for (const auto& p : vc_.parameters()) out.push_back(p);
  return out;
}

void PidLagrangian::save(const std::string& dir) const {
  core_.save(dir);
  vc_.save(dir);
  core::write_file_atomic(dir + "/pid_state.json",
                          core::Json{{"integral", pid_.integral},
                                     {"previous_cost", pid_.previous_cost},
                                     {"multiplier", pid_.multiplier}}
                              .dump());
}

void PidLagrangian::load(const std::string& dir) {
  core_.load(dir);
  vc_.load(dir);
  algos::require_checkpoint_files(dir, {"pid_state.json"});
  const auto doc = core::read_json_file(dir + "/pid_state.json");
  try {
    pid_.integral = doc.at("integral").get<double>();
    pid_.previous_cost = doc.at("previous_cost").get<double>();
    pid_.multiplier = doc.at("multiplier").get<double>();
  } catch (const core::Json::exception& e) {
    throw core::CheckpointError(dir + "/pid_state.json: " + e.what());
  }
}

}  // namespace smarl_plugin
