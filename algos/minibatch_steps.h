// The optimiser steps of one minibatch, taken together. Each network's update runs its forward and
// backward pass and adds its optimiser, with what to log once it has stepped; step() then steps
// them all at once (NetworkOptimizer::step_together: in a data-parallel run one gradient average
// over the ranks for all of them instead of one per network, a third of the collectives of
// DGPPO's Vl, Vh and actor). Only for networks whose losses are independent (no loss reads
// another added network's parameters), so the numbers are those of stepping each in turn.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "algos/network_optimizer.h"
#include "core/metrics.h"

namespace smarl::algos {

class MinibatchSteps {
 public:
  // Logs the step's figures (gradient norm, skip flag, and whatever the update computed) in `row`.
  using Record = std::function<void(const OptimizerStepInfo& info, core::MetricsRow& row)>;

  // After optimizer.backward(loss) of this minibatch.
  void add(NetworkOptimizer& optimizer, Record record);
  // Steps every added optimiser, then runs their records in the order added (the row's keys keep
  // the order of stepping the networks one by one); the list is then empty.
  void step(core::MetricsRow& row);
  bool empty() const { return optimizers_.empty(); }

 private:
  std::vector<NetworkOptimizer*> optimizers_;
  std::vector<Record> records_;
};

// A value network's fit: optimizer.backward(loss), then adds it to `steps` logging
// <network>/{loss, grad_norm, has_nan, max_target, min_target} (target: the regression targets).
void add_value_fit(MinibatchSteps& steps, NetworkOptimizer& optimizer, const torch::Tensor& loss,
                   const torch::Tensor& target, const std::string& network);

}  // namespace smarl::algos
