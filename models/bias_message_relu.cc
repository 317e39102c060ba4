#include "models/bias_message_relu.h"

#include <ATen/ExpandUtils.h>
#include <ATen/Parallel.h>

#include <type_traits>

#include "core/errors.h"
#include "models/avx2_clones.h"
#include "models/relu_bits.h"

namespace smarl::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Graphs per parallel task.
constexpr int64_t kGraphGrain = 16;

// Graphs [begin, end): y = relu((product + bias) + message) on the first N rows of each,
// relu(product
// + bias) on the others.
template <typename T>
inline void forward_graphs(const T* product, const T* bias, const T* message, T* y, int64_t V,
                           int64_t N, int64_t d, int64_t begin, int64_t end) {
  for (int64_t b = begin; b < end; ++b) {
    for (int64_t v = 0; v < V; ++v) {
      const T* p = product + (b * V + v) * d;
      T* out = y + (b * V + v) * d;
      if (v < N) {
        const T* m = message + (b * N + v) * d;
        for (int64_t i = 0; i < d; ++i) out[i] = relu_value((p[i] + bias[i]) + m[i]);
      } else {
        for (int64_t i = 0; i < d; ++i) out[i] = relu_value(p[i] + bias[i]);
      }
    }
  }
}

SMARL_AVX2_CLONES void forward_graphs_float(const float* product, const float* bias,
                                            const float* message, float* y, int64_t V, int64_t N,
                                            int64_t d, int64_t begin, int64_t end) {
  forward_graphs(product, bias, message, y, V, N, d, begin, end);
}

// grad = grad_y through the ReLU (y its output), elements [begin, end).
template <typename T>
inline void backward_elements(const T* grad_y, const T* y, T* grad, int64_t begin, int64_t end) {
  for (int64_t i = begin; i < end; ++i) grad[i] = through_relu(grad_y[i], y[i]);
}

SMARL_AVX2_CLONES void backward_elements_float(const float* grad_y, const float* y, float* grad,
                                               int64_t begin, int64_t end) {
  backward_elements(grad_y, y, grad, begin, end);
}

template <typename T>
void forward_rows(const T* product, const T* bias, const T* message, T* y, int64_t B, int64_t V,
                  int64_t N, int64_t d) {
  at::parallel_for(0, B, kGraphGrain, [&](int64_t begin, int64_t end) {
    if constexpr (std::is_same_v<T, float>) {
      forward_graphs_float(product, bias, message, y, V, N, d, begin, end);
    } else {
      forward_graphs(product, bias, message, y, V, N, d, begin, end);
    }
  });
}

template <typename T>
void backward_rows(const T* grad_y, const T* y, T* grad, int64_t n) {
  at::parallel_for(0, n, 1 << 16, [&](int64_t begin, int64_t end) {
    if constexpr (std::is_same_v<T, float>) {
      backward_elements_float(grad_y, y, grad, begin, end);
    } else {
      backward_elements(grad_y, y, grad, begin, end);
    }
  });
}

torch::Tensor run_forward(const torch::Tensor& product, const torch::Tensor& bias,
                          const torch::Tensor& message, torch::Tensor y) {
  const int64_t B = product.size(0), V = product.size(1), d = product.size(2);
  const int64_t N = message.size(1);
  AT_DISPATCH_FLOATING_TYPES(product.scalar_type(), "bias_message_relu", [&] {
    forward_rows(product.data_ptr<scalar_t>(), bias.data_ptr<scalar_t>(),
                 message.data_ptr<scalar_t>(), y.data_ptr<scalar_t>(), B, V, N, d);
  });
  return y;
}

class BiasMessageRelu : public torch::autograd::Function<BiasMessageRelu> {
 public:
  static torch::Tensor forward(AutogradContext* ctx, torch::Tensor product,
                               const torch::Tensor& bias, const torch::Tensor& message) {
    // In place, as the add_s and relu_ were: the product's own backward needs x and W, not it.
    auto y = run_forward(product, bias, message, product);
    ctx->mark_dirty({product});
    ctx->save_for_backward({y});
    ctx->saved_data["N"] = message.size(1);
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto y = ctx->get_saved_variables()[0];
    const int64_t N = ctx->saved_data["N"].toInt();
    const auto grad_y = grads[0].contiguous();
    auto grad = torch::empty_like(y);
    AT_DISPATCH_FLOATING_TYPES(y.scalar_type(), "bias_message_relu_backward", [&] {
      backward_rows(grad_y.data_ptr<scalar_t>(), y.data_ptr<scalar_t>(), grad.data_ptr<scalar_t>(),
                    y.numel());
    });
    // The bias's gradient as autograd reduces a broadcast add: at::sum_to over [B,V].
    const std::vector<int64_t> bias_shape{y.size(2)};
    const auto grad_bias = at::sum_to(grad, c10::IntArrayRef(bias_shape));
    return {grad, grad_bias, grad.narrow(1, 0, N).clone()};
  }
};

}  // namespace

torch::Tensor bias_message_relu_(torch::Tensor& product, const torch::Tensor& bias,
                                 const torch::Tensor& message) {
  SMARL_CHECK(product.dim() == 3 && bias.dim() == 1 && bias.size(0) == product.size(2) &&
                  message.dim() == 3 && message.size(0) == product.size(0) &&
                  message.size(1) <= product.size(1) && message.size(2) == product.size(2),
              "bias_message_relu expects product [B,V,d], bias [d], message [B,N,d] with N <= V; "
              "got "
                  << product.sizes() << ", " << bias.sizes() << ", " << message.sizes());
  SMARL_CHECK(
      bias.scalar_type() == product.scalar_type() && message.scalar_type() == product.scalar_type(),
      "bias_message_relu: product, bias and message of one floating type");
  if (!product.device().is_cpu() || !product.is_contiguous()) {
    product.add_(bias);
    product.narrow(1, 0, message.size(1)).add_(message);
    return torch::relu_(product);
  }
  const auto b = bias.contiguous(), m = message.contiguous();
  const bool wants_grad = torch::GradMode::is_enabled() &&
                          (product.requires_grad() || b.requires_grad() || m.requires_grad());
  if (!wants_grad) return run_forward(product, b, m, product);
  return BiasMessageRelu::apply(product, b, m);
}

}  // namespace smarl::models
