#include "algos/constraint_value.h"

#include <ATen/record_function.h>

#include "core/errors.h"

namespace smarl::algos {

ConstraintValue::ConstraintValue(const ConstraintValueConfig& config, OnPolicyCore& core)
    : core_(core) {
  models::AgentValueConfig net_config;
  net_config.gnn = models::GnnConfig::with_layers(config.gnn_layers);
  net_config.rnn = core.rnn_config();
  net_config.use_global_info = true;
  net_ = models::AgentValueNet(net_config, core.graph_dims(), core.context().env.num_costs);
  net_->to(core.device());
  optimizer_ = core.make_optimizer(net_->parameters(), config.lr);
}

torch::Tensor ConstraintValue::scan(const Rollout& rollout) {
  torch::NoGradGuard no_grad;
  const auto graphs = on_device(rollout.graphs_with_final(), core_.device());
  const int64_t N = rollout.costs.size(2);
  const auto out = net_->evaluate_sequence(
      graphs, rollout.steps + 1, net_->initial_state(rollout.num_envs, N, graphs.nodes.options()));
  return out.value.transpose(0, 1).to(torch::kCPU);  // [B,T+1,N,H]
}

void ConstraintValue::add_update(const Rollout& mb, const torch::Tensor& target,
                                 MinibatchSteps& steps) {
  RECORD_USER_SCOPE("smarl/update_vh");
  const auto graphs = on_device(mb.graphs, core_.device());
  const int64_t N = mb.costs.size(2);
  const auto out = net_->evaluate_sequence(
      graphs, mb.steps, net_->initial_state(mb.num_envs, N, graphs.nodes.options()),
      core_.chunk_len(mb.steps));
  const auto target_tm = target.transpose(0, 1).to(core_.device());  // [T,B_mb,N,H]
  const auto loss = 0.5 * (out.value - target_tm).pow(2).mean();
  add_value_fit(steps, *optimizer_, loss, target, "Vh");
}

void ConstraintValue::update(const Rollout& mb, const torch::Tensor& target,
                             core::MetricsRow& row) {
  MinibatchSteps steps;
  add_update(mb, target, steps);
  steps.step(row);
}

void ConstraintValue::save(const std::string& dir) const {
  torch::save(net_, dir + "/Vh.pt");
  torch::save(optimizer_->adam(), dir + "/Vh_optimizer.pt");
}

void ConstraintValue::load(const std::string& dir) {
  require_checkpoint_files(dir, {"Vh.pt", "Vh_optimizer.pt"});
  try {
    torch::load(net_, dir + "/Vh.pt");
    torch::load(optimizer_->adam(), dir + "/Vh_optimizer.pt");
  } catch (const c10::Error& e) {
    throw checkpoint_load_error(dir, e);
  }
}

void ConstraintValue::check_non_finite_streak() const { optimizer_->check_non_finite_streak("Vh"); }

}  // namespace smarl::algos
