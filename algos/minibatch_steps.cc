#include "algos/minibatch_steps.h"

#include "core/errors.h"

namespace smarl::algos {

void MinibatchSteps::add(NetworkOptimizer& optimizer, Record record) {
  for (const auto* added : optimizers_) {
    SMARL_CHECK(added != &optimizer, "an optimiser added twice to one minibatch's steps");
  }
  optimizers_.push_back(&optimizer);
  records_.push_back(std::move(record));
}

void MinibatchSteps::step(core::MetricsRow& row) {
  SMARL_CHECK(!optimizers_.empty(), "no optimiser to step");
  const auto infos = NetworkOptimizer::step_together(optimizers_);
  for (size_t i = 0; i < records_.size(); ++i) records_[i](infos[i], row);
  optimizers_.clear();
  records_.clear();
}

void add_value_fit(MinibatchSteps& steps, NetworkOptimizer& optimizer, const torch::Tensor& loss,
                   const torch::Tensor& target, const std::string& network) {
  optimizer.backward(loss);
  const double loss_value = loss.item<double>();
  const double max_target = target.max().item<double>(), min_target = target.min().item<double>();
  steps.add(optimizer, [=](const OptimizerStepInfo& info, core::MetricsRow& row) {
    row.set(network + "/loss", loss_value)
        .set(network + "/grad_norm", info.grad_norm)
        .set(network + "/has_nan", info.skipped ? 1.0 : 0.0)
        .set(network + "/max_target", max_target)
        .set(network + "/min_target", min_target);
  });
}

}  // namespace smarl::algos
