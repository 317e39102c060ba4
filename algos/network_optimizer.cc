#include "algos/network_optimizer.h"

#include <cmath>

#include <ATen/record_function.h>

#include "core/errors.h"

namespace smarl::algos {

NetworkOptimizer::NetworkOptimizer(std::vector<torch::Tensor> parameters,
                                   const NetworkOptimizerConfig& config)
    : parameters_(std::move(parameters)),
      config_(config),
      adam_(parameters_, torch::optim::AdamOptions(config.lr).betas({0.9, 0.999}).eps(1e-8)) {}

void NetworkOptimizer::zero_grad() { adam_.zero_grad(); }

void NetworkOptimizer::set_lr_scale(double scale) {
  SMARL_CHECK(scale > 0.0, "a learning-rate scale must be positive, got " << scale);
  for (auto& group : adam_.param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(config_.lr * scale);
  }
}

double NetworkOptimizer::learning_rate() const {
  return static_cast<const torch::optim::AdamOptions&>(adam_.param_groups().front().options()).lr();
}

OptimizerStepInfo NetworkOptimizer::minimize(const torch::Tensor& loss) {
  zero_grad();
  {
    RECORD_USER_SCOPE("smarl/backward");
    loss.backward();
  }
  return step();
}

OptimizerStepInfo NetworkOptimizer::step() {
  RECORD_USER_SCOPE("smarl/optimizer_step");
  torch::NoGradGuard no_grad;
  const bool ranks = config_.communicator && config_.communicator->world_size() > 1;
  if (ranks) {
    // One all-reduce of [which parameters have a gradient, every gradient (zeros where none)]:
    // a parameter no rank has a gradient for stays without one (Adam skips it, as in one
    // process); the others get the mean over the ranks.
    // Float32 like the gradients, so that the all-reduce runs in float32 (core/distributed.h).
    auto defined = torch::zeros({static_cast<int64_t>(parameters_.size())}, torch::kFloat32);
    std::vector<torch::Tensor> buffers = {defined};
    for (size_t i = 0; i < parameters_.size(); ++i) {
      auto& p = parameters_[i];
      if (p.grad().defined()) {
        defined[static_cast<int64_t>(i)] = 1.0;
      } else {
        p.mutable_grad() = torch::zeros_like(p);
      }
      buffers.push_back(p.grad());
    }
    config_.communicator->average(buffers);
    for (size_t i = 0; i < parameters_.size(); ++i) {
      if (defined[static_cast<int64_t>(i)].item<float>() == 0.0f) {
        parameters_[i].mutable_grad() = torch::Tensor();
      }
    }
  }
  OptimizerStepInfo info;
  // One fused reduction: the sum of squares is non-finite iff some entry is (or it overflows).
  torch::Tensor sum_squares;
  for (const auto& p : parameters_) {
    if (!p.grad().defined()) continue;
    const auto s = p.grad().to(torch::kFloat64).pow(2).sum();
    sum_squares = sum_squares.defined() ? sum_squares + s : s;
  }
  info.grad_norm = sum_squares.defined() ? std::sqrt(sum_squares.item<double>()) : 0.0;
  if (ranks) {
    // The ranks hold the same gradient, but a reduction's last bits may depend on each node's
    // thread count: rank 0's norm decides the clipping and the skip everywhere.
    auto norm = torch::tensor({info.grad_norm}, torch::kFloat64);
    config_.communicator->broadcast({norm}, 0);
    info.grad_norm = norm.item<double>();
  }
  if (!std::isfinite(info.grad_norm)) {
    info.skipped = true;
    ++skipped_total_;
    ++skipped_in_a_row_;
    zero_grad();
    return info;
  }
  skipped_in_a_row_ = 0;
  if (info.grad_norm > config_.max_grad_norm) {
    const double scale = config_.max_grad_norm / info.grad_norm;
    for (auto& p : parameters_) {
      if (p.grad().defined()) p.grad().mul_(scale);
    }
  }
  adam_.step();
  ++steps_taken_;
  return info;
}

void NetworkOptimizer::check_non_finite_streak(const std::string& network) const {
  if (skipped_in_a_row_ >= kMaxNonFiniteStreak) {
    throw core::Error("training stopped: " + std::to_string(skipped_in_a_row_) +
                      " consecutive " + network + " updates had non-finite gradients");
  }
}

}  // namespace smarl::algos
