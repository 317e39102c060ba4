// One optimiser per network, as in the reference (spec/algos.md §3.0 "Gradient step"): Adam with
// bias correction and eps outside the sqrt, global-norm clipping of that network's gradient, and a
// skipped step (no parameter change, Adam moments untouched) when any gradient entry is non-finite.
// In a data-parallel run the gradient is first averaged over the ranks, so every rank clips, skips
// and steps alike and the networks stay equal.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "core/distributed.h"

namespace smarl::algos {

struct NetworkOptimizerConfig {
  double lr = 3e-4;
  double max_grad_norm = 2.0;  // global L2 norm over all of the network's gradients
  // The ranks of a data-parallel run (null: one process): gradients are averaged over them.
  std::shared_ptr<core::Communicator> communicator = nullptr;
};

struct OptimizerStepInfo {
  double grad_norm = 0.0;  // before clipping (what the reference logs)
  bool skipped = false;    // a gradient entry was non-finite
};

// Σ x² over every entry in float64, summed in one fixed order whatever the thread count (so equal
// tensors give equal bits on every rank); non-finite iff some entry is. float32 or float64.
double sum_of_squares(const torch::Tensor& tensor);

class NetworkOptimizer {
 public:
  NetworkOptimizer(std::vector<torch::Tensor> parameters, const NetworkOptimizerConfig& config);

  void zero_grad();
  // zero_grad(), then loss.backward() (the profile's smarl/backward span).
  void backward(const torch::Tensor& loss);
  // Call after loss.backward(): average over the ranks, then clip and step, or skip if the
  // gradient is not finite (a parameter without a gradient counts as a zero one).
  OptimizerStepInfo step();
  // backward(loss), step(): one gradient step.
  OptimizerStepInfo minimize(const torch::Tensor& loss);
  // step() of each, with ranks one gradient average for all of them (the average is element-wise,
  // so the same numbers as stepping them in turn); every one must have the same communicator (or
  // none) and none may appear twice. Infos in the order given.
  static std::vector<OptimizerStepInfo> step_together(
      const std::vector<NetworkOptimizer*>& optimizers);

  // The learning rate of the next steps: the configured one times `scale` (> 0).
  void set_lr_scale(double scale);
  double learning_rate() const;

  int64_t steps_taken() const { return steps_taken_; }
  int64_t skipped_total() const { return skipped_total_; }
  int64_t skipped_in_a_row() const { return skipped_in_a_row_; }
  // Stops the run (core::Error naming `network`) after kMaxNonFiniteStreak skipped steps in a row.
  void check_non_finite_streak(const std::string& network) const;
  static constexpr int64_t kMaxNonFiniteStreak = 20;
  torch::optim::Adam& adam() { return adam_; }
  const std::vector<torch::Tensor>& parameters() const { return parameters_; }

 private:
  // The ranks' average: appends [which parameters have a gradient, every gradient (zeros where
  // none)] to `buffers` and returns the first; drop_unused_gradients takes it after the average.
  torch::Tensor append_gradients(std::vector<torch::Tensor>& buffers);
  void drop_unused_gradients(const torch::Tensor& defined);
  // The norm, then skip, or clip and Adam.
  OptimizerStepInfo clip_and_step();
  // Whether every parameter suits adam_step (CPU, contiguous, float32 or float64); otherwise the
  // step is LibTorch's Adam, the same function.
  static bool takes_fused_adam(const std::vector<torch::Tensor>& parameters);
  // Clip by grad_scale and step every parameter with a gradient, one pass each (adam_step.h).
  void adam_in_one_pass(double grad_scale);

  std::vector<torch::Tensor> parameters_;
  NetworkOptimizerConfig config_;
  torch::optim::Adam adam_;
  bool fused_adam_ = false;
  int64_t steps_taken_ = 0, skipped_total_ = 0, skipped_in_a_row_ = 0;
};

}  // namespace smarl::algos
