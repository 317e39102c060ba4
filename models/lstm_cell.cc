#include "models/lstm_cell.h"

#include "models/init.h"

namespace smarl::models {

LstmCellImpl::LstmCellImpl(int64_t input_dim, int64_t hidden_dim) : hidden_dim_(hidden_dim) {
  input = register_module(
      "input", torch::nn::Linear(torch::nn::LinearOptions(input_dim, 4 * hidden_dim).bias(false)));
  hidden = register_module("hidden", torch::nn::Linear(hidden_dim, 4 * hidden_dim));
  for (int64_t gate = 0; gate < 4; ++gate) {
    init_lecun_normal_rows(input->weight, gate * hidden_dim, hidden_dim);
    init_orthogonal_rows(hidden->weight, gate * hidden_dim, hidden_dim);
  }
  torch::NoGradGuard no_grad;
  hidden->bias.zero_();
}

torch::Tensor LstmCellImpl::input_gates(const torch::Tensor& x) { return input(x); }

std::pair<torch::Tensor, torch::Tensor> LstmCellImpl::step(const torch::Tensor& gates,
                                                           const torch::Tensor& c,
                                                           const torch::Tensor& h) {
  const auto g = (gates + hidden(h)).chunk(4, -1);
  const auto c_next = torch::sigmoid(g[1]) * c + torch::sigmoid(g[0]) * torch::tanh(g[2]);
  const auto h_next = torch::sigmoid(g[3]) * torch::tanh(c_next);
  return {c_next, h_next};
}

std::pair<torch::Tensor, torch::Tensor> LstmCellImpl::forward(const torch::Tensor& x,
                                                              const torch::Tensor& c,
                                                              const torch::Tensor& h) {
  return step(input_gates(x), c, h);
}

int64_t LstmCellImpl::macs(int64_t rows) const {
  return rows * 4 * hidden_dim_ * (input->weight.size(1) + hidden_dim_);
}

}  // namespace smarl::models
