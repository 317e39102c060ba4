// LayerNorm over the last axis with a learnable scale γ and bias β (as torch::nn::LayerNorm, whose
// parameter names "weight" and "bias" it keeps, so checkpoints load either way):
//   y = (x − μ) · r · γ + β,   μ, σ² the row's mean and biased variance, r = 1 / sqrt(σ² + eps).
// On CPU forward and backward are one loop over rows each. LibTorch 1.13's CPU backward took
// 1.4 ms for x [3072,64] (5× its forward; 6–9 ms at width 256), which made it the costliest op of
// a training iteration (`smarl bench train --profile`); this backward is one pass over x and g:
//   ∂x = r · (a − mean(a) − x̂ · mean(a · x̂)),  a = g · γ,  x̂ = (x − μ) · r,
//   ∂γ = Σ_rows g · x̂,  ∂β = Σ_rows g   (summed per fixed block of rows, then over the blocks in
// order, so that the result does not depend on the thread count).
#pragma once

#include <torch/torch.h>

namespace smarl::models {

// x [..., W], weight and bias [W]. Off the CPU: torch::layer_norm.
torch::Tensor layer_norm(const torch::Tensor& x, const torch::Tensor& weight,
                         const torch::Tensor& bias, double eps);

// relu(layer_norm(x, ...)) as one op (the MLP's hidden layers): the ReLU applied in the forward
// loop and taken back in the backward one, which saves LibTorch's two passes (clamp_min and
// threshold_backward) over the output; the same numbers as the two ops.
torch::Tensor layer_norm_relu(const torch::Tensor& x, const torch::Tensor& weight,
                              const torch::Tensor& bias, double eps);

class LayerNormImpl : public torch::nn::Module {
 public:
  LayerNormImpl(int64_t width, double eps);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor forward_relu(const torch::Tensor& x);  // layer_norm_relu

  torch::Tensor weight;  // [W], initialised to 1
  torch::Tensor bias;    // [W], initialised to 0

 private:
  double eps_;
};
TORCH_MODULE(LayerNorm);

}  // namespace smarl::models
