// The reference MLP (spec/algos.md §1.1): for every hidden size, Dense (orthogonal init, zero bias)
// -> LayerNorm (eps 1e-6, learnable scale and bias) -> activation, except that the last layer has
// no LayerNorm and activation when act_final is false. Every network of the repo uses ReLU.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/torch.h>

#include "core/config.h"
#include "models/layer_norm.h"

namespace smarl::models {

struct MlpConfig {
  std::vector<int> hidden_sizes = {64, 64};
  bool act_final = true;     // LayerNorm + ReLU after the last Dense too
  double scale_final = 1.0;  // the last Dense's kernel is scale_final · orthogonal

  template <class V>
  void visit(V& v) {
    v("hidden_sizes", hidden_sizes, core::Range<int>{1, 1 << 20});
    v("act_final", act_final);
    v("scale_final", scale_final, core::Range<double>{0.0, 1e6});
  }
};

class MlpImpl : public torch::nn::Module {
 public:
  MlpImpl(int64_t input_dim, const MlpConfig& config);

  // x [..., input_dim] -> [..., output_dim()]
  torch::Tensor forward(torch::Tensor x);

  int64_t output_dim() const { return output_dim_; }
  // Multiply-accumulates of one forward over `rows` rows (LayerNorm and ReLU not counted).
  int64_t macs(int64_t rows) const;

 private:
  std::vector<torch::nn::Linear> dense_;
  std::vector<LayerNorm> norm_;  // one per Dense that is followed by an activation
  int64_t input_dim_;
  int64_t output_dim_;
};
TORCH_MODULE(Mlp);

}  // namespace smarl::models
