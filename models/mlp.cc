#include "models/mlp.h"

#include <string>

#include "core/errors.h"
#include "models/init.h"

namespace smarl::models {

MlpImpl::MlpImpl(int64_t input_dim, const MlpConfig& config)
    : input_dim_(input_dim), output_dim_(input_dim) {
  SMARL_CHECK(!config.hidden_sizes.empty(), "an MLP needs at least one layer");
  int64_t in = input_dim;
  const size_t layers = config.hidden_sizes.size();
  for (size_t i = 0; i < layers; ++i) {
    const int64_t out = config.hidden_sizes[i];
    const bool last = i + 1 == layers;
    auto dense = register_module("dense" + std::to_string(i), torch::nn::Linear(in, out));
    init_orthogonal(dense, last ? config.scale_final : 1.0);
    dense_.push_back(dense);
    if (!last || config.act_final) {
      norm_.push_back(register_module("norm" + std::to_string(i), LayerNorm(out, 1e-6)));
    }
    in = out;
  }
  output_dim_ = in;
}

torch::Tensor MlpImpl::forward(torch::Tensor x) {
  for (size_t i = 0; i < dense_.size(); ++i) {
    x = dense_[i](x);
    if (i < norm_.size()) x = norm_[i]->forward_relu(x);
  }
  return x;
}

int64_t MlpImpl::macs(int64_t rows) const {
  int64_t total = 0;
  for (const auto& dense : dense_) total += rows * dense->weight.size(0) * dense->weight.size(1);
  return total;
}

}  // namespace smarl::models
