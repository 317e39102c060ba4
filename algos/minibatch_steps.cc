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

}  // namespace smarl::algos
