// flax's LSTMCell (spec/algos.md §1.4):
//   i = σ(W_ii x + W_hi h + b_hi), f = σ(W_if x + W_hf h + b_hf),
//   g = tanh(W_ig x + W_hg h + b_hg), o = σ(W_io x + W_ho h + b_ho)
//   c' = f ⊙ c + i ⊙ g,  h' = o ⊙ tanh(c')
// Unlike LibTorch's LSTMCell: the input Denses have no bias, the recurrent ones do, and there is no
// forget-gate offset. Input kernels lecun-normal, recurrent kernels orthogonal, biases 0.
#pragma once

#include <cstdint>
#include <utility>

#include <torch/torch.h>

namespace smarl::models {

class LstmCellImpl : public torch::nn::Module {
 public:
  LstmCellImpl(int64_t input_dim, int64_t hidden_dim);

  // x [M,input_dim], c [M,hidden], h [M,hidden] -> (c', h'), each [M,hidden]
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x, const torch::Tensor& c,
                                                  const torch::Tensor& h);

  // x [...,input_dim] -> [...,4·hidden] (gates i|f|g|o), independent of the carry.
  torch::Tensor input_gates(const torch::Tensor& x);
  std::pair<torch::Tensor, torch::Tensor> step(const torch::Tensor& gates, const torch::Tensor& c,
                                               const torch::Tensor& h);

  int64_t macs(int64_t rows) const;

  // Parameters, rows in gate order i|f|g|o:
  torch::nn::Linear input{nullptr};   // input_dim -> 4·hidden, no bias
  torch::nn::Linear hidden{nullptr};  // hidden -> 4·hidden, with bias

 private:
  int64_t hidden_dim_;
};
TORCH_MODULE(LstmCell);

}  // namespace smarl::models
