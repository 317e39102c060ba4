// flax's GRUCell (spec/algos.md §1.4), not LibTorch's: LibTorch's GRUCell has two redundant biases
// (b_hr, b_hz) and so a different parameter count (24,960 instead of 24,832 at width 64).
//   r  = σ(W_ir x + b_ir + W_hr h)
//   z  = σ(W_iz x + b_iz + W_hz h)
//   n  = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))
//   h' = (1 - z) ⊙ n + z ⊙ h
// Input kernels lecun-normal, recurrent kernels orthogonal (each gate's block on its own), biases
// 0.
#pragma once

#include <cstdint>

#include <torch/torch.h>

namespace smarl::models {

class GruCellImpl : public torch::nn::Module {
 public:
  GruCellImpl(int64_t input_dim, int64_t hidden_dim);

  // x [M,input_dim], h [M,hidden] -> h' [M,hidden]
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& h);

  // The input half, which does not depend on h, so a sequence computes it for all steps at once:
  // x [...,input_dim] -> [...,3·hidden] (gates r|z|n).
  torch::Tensor input_gates(const torch::Tensor& x);
  // The recurrent half: input_gates(x) [M,3·hidden], h [M,hidden] -> h' [M,hidden].
  torch::Tensor step(const torch::Tensor& gates, const torch::Tensor& h);

  int64_t macs(int64_t rows) const;

  // Parameters, rows in gate order r|z|n:
  torch::nn::Linear input{nullptr};   // input_dim -> 3·hidden, with bias b_ir|b_iz|b_in
  torch::nn::Linear hidden{nullptr};  // hidden -> 3·hidden, no bias
  torch::Tensor hidden_bias_n;        // [hidden], b_hn (the only recurrent bias)

 private:
  int64_t hidden_dim_;
};
TORCH_MODULE(GruCell);

}  // namespace smarl::models
