#include "algos/network_optimizer.h"

#include <cmath>

#include <ATen/record_function.h>

#include "algos/adam_step.h"
#include "core/errors.h"

namespace smarl::algos {

NetworkOptimizer::NetworkOptimizer(std::vector<torch::Tensor> parameters,
                                   const NetworkOptimizerConfig& config)
    : parameters_(std::move(parameters)),
      config_(config),
      adam_(parameters_, torch::optim::AdamOptions(config.lr).betas({0.9, 0.999}).eps(1e-8)),
      fused_adam_(takes_fused_adam(parameters_)) {}

void NetworkOptimizer::zero_grad() {
  if (!fused_adam_) return adam_.zero_grad();
  // LibTorch's zero_grad fills every gradient with zeros, and backward then adds into them (two
  // ops per parameter); without a gradient, backward hands its result over. A parameter left
  // without one by a backward still steps as with a zero gradient once Adam has its moments
  // (adam_in_one_pass), as it did after LibTorch's zero_grad.
  for (auto& p : parameters_) p.mutable_grad().reset();
}

void NetworkOptimizer::set_lr_scale(double scale) {
  SMARL_CHECK(scale > 0.0, "a learning-rate scale must be positive, got " << scale);
  for (auto& group : adam_.param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(config_.lr * scale);
  }
}

double NetworkOptimizer::learning_rate() const {
  return static_cast<const torch::optim::AdamOptions&>(adam_.param_groups().front().options()).lr();
}

void NetworkOptimizer::backward(const torch::Tensor& loss) {
  zero_grad();
  RECORD_USER_SCOPE("smarl/backward");
  loss.backward();
}

OptimizerStepInfo NetworkOptimizer::minimize(const torch::Tensor& loss) {
  backward(loss);
  return step();
}

double sum_of_squares(const torch::Tensor& tensor) {
  SMARL_CHECK(tensor.scalar_type() == torch::kFloat32 || tensor.scalar_type() == torch::kFloat64,
              "sum_of_squares takes float32 or float64, got " << tensor.scalar_type());
  const auto values = tensor.to(torch::kCPU).contiguous();
  const int64_t n = values.numel();
  // Four partial sums, then ((s0 + s1) + (s2 + s3)): a fixed order, not a thread split.
  auto sum = [n](const auto* x) {
    double partial[4] = {0.0, 0.0, 0.0, 0.0};
    int64_t i = 0;
    for (; i + 4 <= n; i += 4) {
      for (int j = 0; j < 4; ++j) {
        const double v = static_cast<double>(x[i + j]);
        partial[j] += v * v;
      }
    }
    for (; i < n; ++i) partial[0] += static_cast<double>(x[i]) * static_cast<double>(x[i]);
    return (partial[0] + partial[1]) + (partial[2] + partial[3]);
  };
  return values.scalar_type() == torch::kFloat32 ? sum(values.data_ptr<float>())
                                                 : sum(values.data_ptr<double>());
}

OptimizerStepInfo NetworkOptimizer::step() { return step_together({this}).front(); }

std::vector<OptimizerStepInfo> NetworkOptimizer::step_together(
    const std::vector<NetworkOptimizer*>& optimizers) {
  RECORD_USER_SCOPE("smarl/optimizer_step");
  torch::NoGradGuard no_grad;
  SMARL_CHECK(!optimizers.empty(), "step_together needs an optimiser");
  const auto& communicator = optimizers.front()->config_.communicator;
  for (size_t i = 0; i < optimizers.size(); ++i) {
    SMARL_CHECK(optimizers[i]->config_.communicator == communicator,
                "optimisers stepped together must share one communicator");
    for (size_t j = 0; j < i; ++j) {
      SMARL_CHECK(optimizers[j] != optimizers[i], "an optimiser stepped twice in one call");
    }
  }
  if (communicator && communicator->world_size() > 1) {
    // One average of every optimiser's buffers, float32 like the gradients, so that it runs in
    // float32 (core/distributed.h).
    std::vector<torch::Tensor> buffers, defined;
    for (auto* optimizer : optimizers) defined.push_back(optimizer->append_gradients(buffers));
    communicator->average(buffers);
    for (size_t i = 0; i < optimizers.size(); ++i) optimizers[i]->drop_unused_gradients(defined[i]);
  }
  std::vector<OptimizerStepInfo> infos;
  for (auto* optimizer : optimizers) infos.push_back(optimizer->clip_and_step());
  return infos;
}

torch::Tensor NetworkOptimizer::append_gradients(std::vector<torch::Tensor>& buffers) {
  // A parameter no rank has a gradient for stays without one (Adam skips it, as in one process);
  // the others get the mean over the ranks.
  auto defined = torch::zeros({static_cast<int64_t>(parameters_.size())}, torch::kFloat32);
  buffers.push_back(defined);
  auto flags = defined.accessor<float, 1>();
  for (size_t i = 0; i < parameters_.size(); ++i) {
    auto& p = parameters_[i];
    if (p.grad().defined()) {
      flags[static_cast<int64_t>(i)] = 1.0f;
    } else {
      p.mutable_grad() = torch::zeros_like(p);
    }
    buffers.push_back(p.grad());
  }
  return defined;
}

void NetworkOptimizer::drop_unused_gradients(const torch::Tensor& defined) {
  const auto flags = defined.accessor<float, 1>();
  for (size_t i = 0; i < parameters_.size(); ++i) {
    if (flags[static_cast<int64_t>(i)] == 0.0f) parameters_[i].mutable_grad() = torch::Tensor();
  }
}

OptimizerStepInfo NetworkOptimizer::clip_and_step() {
  OptimizerStepInfo info;
  // Every rank holds the same averaged gradient bits and sums them in the same fixed order
  // (sum_of_squares), so every rank gets the same norm, clips and skips alike, whatever its
  // thread count: no broadcast of rank 0's norm.
  double sum_squares = 0.0;
  for (const auto& p : parameters_) {
    if (p.grad().defined()) sum_squares += sum_of_squares(p.grad());
  }
  info.grad_norm = std::sqrt(sum_squares);
  if (!std::isfinite(info.grad_norm)) {
    info.skipped = true;
    ++skipped_total_;
    ++skipped_in_a_row_;
    zero_grad();
    return info;
  }
  skipped_in_a_row_ = 0;
  const double scale =
      info.grad_norm > config_.max_grad_norm ? config_.max_grad_norm / info.grad_norm : 1.0;
  if (fused_adam_) {
    adam_in_one_pass(scale);
  } else {
    if (scale != 1.0) {
      for (auto& p : parameters_) {
        if (p.grad().defined()) p.grad().mul_(scale);
      }
    }
    adam_.step();
  }
  ++steps_taken_;
  return info;
}

bool NetworkOptimizer::takes_fused_adam(const std::vector<torch::Tensor>& parameters) {
  for (const auto& p : parameters) {
    if (!p.device().is_cpu() || !p.is_contiguous() ||
        (p.scalar_type() != torch::kFloat32 && p.scalar_type() != torch::kFloat64)) {
      return false;
    }
  }
  return true;
}

void NetworkOptimizer::adam_in_one_pass(double grad_scale) {
  const auto& options =
      static_cast<const torch::optim::AdamOptions&>(adam_.param_groups().front().options());
  SMARL_CHECK(options.weight_decay() == 0.0 && !options.amsgrad(),
              "the one-pass Adam has no weight decay and no amsgrad");
  AdamStepConfig step;
  step.lr = options.lr();
  step.beta1 = std::get<0>(options.betas());
  step.beta2 = std::get<1>(options.betas());
  step.eps = options.eps();
  step.grad_scale = grad_scale;
  auto& states = adam_.state();
  for (auto& p : parameters_) {
    auto& grad = p.mutable_grad();
    // LibTorch's Adam keys its state by the parameter's TensorImpl, so that save and load (and a
    // checkpoint of an earlier binary) find the same moments.
    const auto key = c10::guts::to_string(p.unsafeGetTensorImpl());
    auto found = states.find(key);
    if (!grad.defined()) {
      // Never had a gradient: no step, as in LibTorch's Adam. Had one: a zero one (zero_grad).
      if (found == states.end()) continue;
      grad = torch::zeros_like(p);
    } else if (!grad.is_contiguous()) {
      grad = grad.contiguous();
    }
    if (found == states.end()) {
      found = states.emplace(key, std::make_unique<torch::optim::AdamParamState>()).first;
    }
    adam_step(p, grad, static_cast<torch::optim::AdamParamState&>(*found->second), step);
  }
}

void NetworkOptimizer::check_non_finite_streak(const std::string& network) const {
  if (skipped_in_a_row_ >= kMaxNonFiniteStreak) {
    throw core::Error("training stopped: " + std::to_string(skipped_in_a_row_) +
                      " consecutive " + network + " updates had non-finite gradients");
  }
}

}  // namespace smarl::algos
