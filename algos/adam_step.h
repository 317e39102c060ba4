// Adam's update of one CPU parameter in a single pass over its entries, on the state of a
// torch::optim::Adam (so that its checkpoints, save and load stay LibTorch's): the arithmetic of
// torch::optim::Adam::step (bias correction, eps outside the sqrt, no weight decay, no amsgrad),
//   g ← s g (s: the clip scale, written back to the gradient as Tensor::mul_ did)
//   m ← β1 m + (1 − β1) g,  v ← β2 v + (1 − β2) g²
//   p ← p − (lr / (1 − β1ᵗ)) m / (√v / √(1 − β2ᵗ) + eps)
// LibTorch's step is ~8 ops per parameter (mul_, add_, mul_, addcmul_, sqrt, div, add_, addcdiv_)
// plus a state lookup keyed by a formatted pointer: with ~30 small parameters per network and
// three networks stepped 16 times per iteration, ~12k dispatched ops per training iteration for a
// few hundred thousand multiply-adds. Rounded as LibTorch's vectorised kernels round (they fuse
// some multiplies and adds; adam_step.cc says which), so bitwise equal to its step where those
// kernels run, and equal within float rounding to its non-vectorised build.
#pragma once

#include <torch/torch.h>

namespace smarl::algos {

struct AdamStepConfig {
  double lr = 1e-3;
  double beta1 = 0.9, beta2 = 0.999;
  double eps = 1e-8;
  double grad_scale = 1.0;  // the global-norm clip's factor (1: not clipped)
};

// One step of `param` (CPU, contiguous, float32 or float64) with gradient `grad` (same shape and
// type) on `state`: its step count is advanced and its moments,
// created as zeros on the first step as LibTorch's Adam does, are updated in place.
void adam_step(torch::Tensor& param, torch::Tensor& grad, torch::optim::AdamParamState& state,
               const AdamStepConfig& config);

}  // namespace smarl::algos
