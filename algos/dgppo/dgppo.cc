#include "algos/dgppo/dgppo.h"

#include <filesystem>

#include <ATen/record_function.h>

#include "algos/advantage.h"
#include "algos/dec_ocp_gae.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/timer.h"

namespace smarl::algos {

Dgppo::Dgppo(const DgppoConfig& config, const AlgoContext& context)
    : OnPolicyAlgorithm(config.common, context),
      config_(config),
      cbf_weight_(make_cbf_weight_schedule(config, context.total_iterations)) {
  models::AgentValueConfig vh_config;
  vh_config.gnn = models::GnnConfig::with_layers(config.Vh_gnn_layers);
  // DGPPO's Vh has a one-layer GRU fed the actor's carry (spec §1.7), or none with use_rnn off.
  vh_config.rnn.enabled = config.common.use_rnn;
  vh_config.rnn.cell = "gru";
  vh_config.rnn.layers = 1;
  vh_config.use_global_info = false;
  vh_ = models::AgentValueNet(vh_config, core_.graph_dims(), context.env.num_costs);
  vh_->to(context.device);
  vh_optimizer_ = core_.make_optimizer(vh_->parameters(), config.lr_Vh);
}

torch::Tensor Dgppo::vh_carry(const torch::Tensor& actor_state) {
  return models::AgentValueNetImpl::actor_carry(core_.actor()->own_stream_state(actor_state));
}

torch::Tensor Dgppo::barrier_values(const Rollout& rollout) {
  RECORD_USER_SCOPE("smarl/barrier_values");
  const auto device = core_.device();
  const int64_t T = rollout.steps, B = rollout.num_envs;
  const auto states = rollout.rnn_states.to(device);  // [T,B,N,L,C,W]
  const auto flat_states = states.flatten(0, 1);      // [T·B,N,L,C,W]
  auto values = vh_->forward_with_carry(on_device(rollout.graphs, device),
                                        vh_carry(flat_states))
                    .value;  // [T·B,N,H]
  const auto final_graph = on_device(rollout.final_graph, device);
  const auto final_state = core_.actor()->next_state(final_graph, states[T - 1]);
  const auto final_value =
      vh_->forward_with_carry(final_graph, vh_carry(final_state)).value;  // [B,N,H]
  values = torch::cat({values, final_value}).view({T + 1, B, values.size(1), values.size(2)});
  return values.transpose(0, 1);  // [B,T+1,N,H]
}

void Dgppo::add_vh_update(const Rollout& det_mb, const torch::Tensor& qh_det_mb,
                          MinibatchSteps& steps) {
  RECORD_USER_SCOPE("smarl/update_vh");
  const auto states = det_mb.rnn_states.to(core_.device()).flatten(0, 1);
  const auto pred = vh_->forward_with_carry(on_device(det_mb.graphs, core_.device()),
                                            vh_carry(states))
                        .value;  // [T·B_mb,N,H]
  const auto target = qh_det_mb.transpose(0, 1).flatten(0, 1).to(core_.device());
  const auto loss = 0.5 * (pred - target).pow(2).mean();
  vh_optimizer_->backward(loss);
  const double loss_value = loss.item<double>();
  steps.add(*vh_optimizer_, [=](const OptimizerStepInfo& info, core::MetricsRow& row) {
    row.set("Vh/loss_Vh", loss_value)
        .set("Vh/grad_Vh_norm", info.grad_norm)
        .set("Vh/grad_Vh_has_nan", info.skipped ? 1.0 : 0.0);
  });
}

core::MetricsRow Dgppo::update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) {
  const int64_t T = rollout.steps, B = rollout.num_envs;
  // The deterministic rollout from fresh initial states with the pre-update policy (step 0), or
  // the training rollout itself for vh_rollout = "stochastic".
  const bool own_rollout = config_.vh_rollout == kDeterministicVhRollout;
  Rollout deterministic;
  double det_seconds = 0.0;
  if (own_rollout) {
    std::vector<uint64_t> det_seeds(env.num_envs());
    for (auto& seed : det_seeds)
      seed = core::derive_seed(core_.context().seed, core_.context().rank_purpose("det_rollout"),
                               det_rollouts_++);
    const core::Stopwatch det_clock;
    deterministic = core_.collect_deterministic(env, det_seeds);
    det_seconds = det_clock.seconds();
    SMARL_CHECK(deterministic.num_envs == B && deterministic.steps == T,
                "the deterministic rollout must match the batch");
  }
  const Rollout& det = own_rollout ? deterministic : rollout;

  const GaeConfig gae = core_.gae_config();
  const CbfConditionConfig cbf{config_.alpha, config_.cbf_eps, env.spec().dt};
  const double weight = cbf_weight_.value(iteration);
  core::MetricsRow row;
  if (own_rollout) row.set("time/det_rollout", det_seconds);  // part of the trainer's time/update
  // Seconds of each part of the update (beyond the deterministic rollout), over all epochs.
  double advantage_s = 0.0, vl_s = 0.0, vh_s = 0.0, policy_s = 0.0;
  for (int epoch = 0; epoch < config_.common.epoch_ppo; ++epoch) {
    torch::Tensor advantage, qh_det;
    double safe_data = 0.0;
    const core::Stopwatch advantage_clock;
    const CostAdvantage cost = core_.cost_advantage(rollout, -rollout.rewards.transpose(0, 1));
    const auto& ql = cost.ql;  // [B,T]
    {
      torch::NoGradGuard no_grad;
      const auto vh = barrier_values(rollout).to(torch::kCPU);  // [B,T+1,N,H]
      const auto merged = cbf_advantage(cost.normalized, vh, weight, cbf);
      advantage = merged.advantage;  // [B,T,N]
      safe_data = merged.safe_fraction;
      // Vh targets on the deterministic rollout (its Ql, bootstrapped on the stochastic Vl as
      // in the reference, is discarded).
      const auto vh_det = own_rollout ? barrier_values(det).to(torch::kCPU) : vh;
      qh_det = compute_dec_ocp_gae(det.costs.transpose(0, 1), -det.rewards.transpose(0, 1), vh_det,
                                   cost.vl, gae)
                   .qh;  // [B,T,N,H]
    }
    advantage_s += advantage_clock.seconds();
    for (const auto& index : core_.minibatches(B, T)) {
      // The three networks' losses are independent: their optimiser steps are taken together
      // (one gradient average over the ranks), counted in time/update_policy.
      MinibatchSteps steps;
      const core::Stopwatch vl_clock;
      const Rollout mb = rollout.select_envs(index);
      core_.add_vl_update(mb, ql.index_select(0, index), steps);
      vl_s += vl_clock.seconds();

      const core::Stopwatch vh_clock;
      add_vh_update(det.select_envs(index), qh_det.index_select(0, index), steps);
      vh_s += vh_clock.seconds();

      const core::Stopwatch policy_clock;
      core_.add_policy_update(mb, advantage.index_select(0, index), steps);
      steps.step(row);
      policy_s += policy_clock.seconds();
    }
    row.set("eval/safe_data", safe_data);
  }
  // Parts of the trainer's time/update.
  row.set("time/advantages", advantage_s)
      .set("time/update_Vl", vl_s)
      .set("time/update_Vh", vh_s)
      .set("time/update_policy", policy_s);
  row.set("cbf_weight", weight);
  core_.check_non_finite_streak();
  vh_optimizer_->check_non_finite_streak("Vh");
  return row;
}

int64_t Dgppo::extra_rollouts_per_update() const {
  return config_.vh_rollout == kDeterministicVhRollout ? 1 : 0;
}

std::vector<torch::Tensor> Dgppo::parameters() const {
  auto out = core_.parameters();
  for (const auto& p : vh_->parameters()) out.push_back(p);
  return out;
}

void Dgppo::save(const std::string& dir) const {
  core_.save(dir);
  torch::save(vh_, dir + "/Vh.pt");
  torch::save(vh_optimizer_->adam(), dir + "/Vh_optimizer.pt");
  core::write_file_atomic(dir + "/dgppo_state.json",
                          core::Json{{"det_rollouts", det_rollouts_}}.dump());
}

void Dgppo::load(const std::string& dir) {
  core_.load(dir);
  require_checkpoint_files(dir, {"Vh.pt", "Vh_optimizer.pt", "dgppo_state.json"});
  try {
    torch::load(vh_, dir + "/Vh.pt");
    torch::load(vh_optimizer_->adam(), dir + "/Vh_optimizer.pt");
  } catch (const c10::Error& e) {
    throw checkpoint_load_error(dir, e);
  }
  det_rollouts_ = core::Json::parse(core::read_file(dir + "/dgppo_state.json"))
                      .at("det_rollouts")
                      .get<uint64_t>();
}

}  // namespace smarl::algos
