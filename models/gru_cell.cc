#include "models/gru_cell.h"

#include "models/init.h"

namespace smarl::models {

GruCellImpl::GruCellImpl(int64_t input_dim, int64_t hidden_dim) : hidden_dim_(hidden_dim) {
  input = register_module("input", torch::nn::Linear(input_dim, 3 * hidden_dim));
  hidden = register_module(
      "hidden",
      torch::nn::Linear(torch::nn::LinearOptions(hidden_dim, 3 * hidden_dim).bias(false)));
  hidden_bias_n = register_parameter("hidden_bias_n", torch::zeros({hidden_dim}));
  for (int64_t gate = 0; gate < 3; ++gate) {
    init_lecun_normal_rows(input->weight, gate * hidden_dim, hidden_dim);
    init_orthogonal_rows(hidden->weight, gate * hidden_dim, hidden_dim);
  }
  torch::NoGradGuard no_grad;
  input->bias.zero_();
}

torch::Tensor GruCellImpl::input_gates(const torch::Tensor& x) { return input(x); }

torch::Tensor GruCellImpl::step(const torch::Tensor& gates, const torch::Tensor& h) {
  const auto gi = gates.chunk(3, -1);
  const auto gh = hidden(h).chunk(3, -1);
  const auto r = torch::sigmoid(gi[0] + gh[0]);
  const auto z = torch::sigmoid(gi[1] + gh[1]);
  const auto n = torch::tanh(gi[2] + r * (gh[2] + hidden_bias_n));
  return n + z * (h - n);  // (1 - z) n + z h
}

torch::Tensor GruCellImpl::forward(const torch::Tensor& x, const torch::Tensor& h) {
  return step(input_gates(x), h);
}

int64_t GruCellImpl::macs(int64_t rows) const {
  return rows * 3 * hidden_dim_ * (input->weight.size(1) + hidden_dim_);
}

}  // namespace smarl::models
