#include "models/layer_norm.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include <ATen/Parallel.h>

#include "core/errors.h"
#include "models/avx2_clones.h"
#include "models/relu_bits.h"

namespace smarl::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Rows per block of the parameter gradients' partial sums (and per parallel task).
constexpr int64_t kBlockRows = 256;

// Rows normalised together: their running sums are independent chains of dependent additions (a
// row's 64 adds one after another), interleaved so that the CPU works on several at once.
constexpr int64_t kInterleavedRows = 8;

// y = (x − μ) · rstd · γ + β (then the ReLU) for a row whose μ and rstd are known.
template <typename T>
inline void write_row(const T* xr, const T* gamma, const T* beta, T mu, T inv, T* yr, int64_t W,
                      bool relu) {
  for (int64_t i = 0; i < W; ++i) yr[i] = (xr[i] - mu) * inv * gamma[i] + beta[i];
  if (relu) {
    for (int64_t i = 0; i < W; ++i) yr[i] = relu_value(yr[i]);
  }
}

// Per row: the running sum of x from 0 in column order, μ = sum / W, the running sum of
// (x − μ)² likewise, rstd = 1 / sqrt(squares / W + eps). Blocks of kInterleavedRows rows run
// their sums side by side, each row's in its own order, so the same bits as one row at a time
// (the rows past the last whole block).
template <typename T>
SMARL_INLINE_INTO_CLONES void normalize_rows(const T* x, const T* gamma, const T* beta, T* y,
                                             T* mean, T* rstd, int64_t W, double eps, bool relu,
                                             int64_t begin, int64_t end) {
  constexpr int64_t L = kInterleavedRows;
  const T width = static_cast<T>(W), epsilon = static_cast<T>(eps);
  int64_t r = begin;
  for (; r + L <= end; r += L) {
    const T* xb = x + r * W;
    T sum[L] = {}, mu[L], squares[L] = {};
    for (int64_t i = 0; i < W; ++i) {
      for (int64_t l = 0; l < L; ++l) sum[l] += xb[l * W + i];
    }
    for (int64_t l = 0; l < L; ++l) mu[l] = sum[l] / width;
    for (int64_t i = 0; i < W; ++i) {
      for (int64_t l = 0; l < L; ++l) {
        const T d = xb[l * W + i] - mu[l];
        squares[l] += d * d;
      }
    }
    for (int64_t l = 0; l < L; ++l) {
      const T inv = T(1) / std::sqrt(squares[l] / width + epsilon);
      write_row(xb + l * W, gamma, beta, mu[l], inv, y + (r + l) * W, W, relu);
      mean[r + l] = mu[l];
      rstd[r + l] = inv;
    }
  }
  for (; r < end; ++r) {
    const T* xr = x + r * W;
    T sum = T(0);
    for (int64_t i = 0; i < W; ++i) sum += xr[i];
    const T mu = sum / width;
    T squares = T(0);
    for (int64_t i = 0; i < W; ++i) squares += (xr[i] - mu) * (xr[i] - mu);
    const T inv = T(1) / std::sqrt(squares / width + epsilon);
    write_row(xr, gamma, beta, mu, inv, y + r * W, W, relu);
    mean[r] = mu;
    rstd[r] = inv;
  }
}

// One block of rows: ∂x of its rows, and its partial sums of ∂γ and ∂β. With kRelu the incoming
// gradient is first taken through the ReLU as LibTorch's threshold_backward does: 0 where the
// forward's output (after the ReLU, `relu_out`) is <= 0. Per row the running sums of a = g·γ and
// a·x̂ in column order (groups of kInterleavedRows rows side by side, each in its own order); per
// column the running sums of g·x̂ and g over the rows in row order, one row at a time (a loop over
// the columns that vectorises). The same bits as one row at a time.
template <typename T, bool kRelu>
SMARL_INLINE_INTO_CLONES void normalize_rows_backward(const T* g, const T* x, const T* gamma,
                                                      const T* mean, const T* rstd,
                                                      const T* relu_out, T* gx, T* partial_gamma,
                                                      T* partial_beta, int64_t W, int64_t begin,
                                                      int64_t end) {
  constexpr int64_t L = kInterleavedRows;
  const T width = static_cast<T>(W);
  std::fill(partial_gamma, partial_gamma + W, T(0));
  std::fill(partial_beta, partial_beta + W, T(0));
  const auto grad = [&](int64_t r, int64_t i) {
    return kRelu ? through_relu(g[r * W + i], relu_out[r * W + i]) : g[r * W + i];
  };
  // Row r's terms of the parameters' sums, and its ∂x = rstd (g γ − mean(a) − x̂ mean(a x̂)).
  const auto finish_row = [&](int64_t r, T sum_a, T sum_ax) {
    const T* xr = x + r * W;
    T* gxr = gx + r * W;
    const T mu = mean[r], inv = rstd[r];
    for (int64_t i = 0; i < W; ++i) {
      const T xhat = (xr[i] - mu) * inv;
      const T gi = grad(r, i);
      partial_gamma[i] += gi * xhat;
      partial_beta[i] += gi;
    }
    const T mean_a = sum_a / width, mean_ax = sum_ax / width;
    for (int64_t i = 0; i < W; ++i) {
      const T xhat = (xr[i] - mu) * inv;
      gxr[i] = inv * (grad(r, i) * gamma[i] - mean_a - xhat * mean_ax);
    }
  };
  int64_t r = begin;
  for (; r + L <= end; r += L) {
    T sum_a[L] = {}, sum_ax[L] = {};
    for (int64_t i = 0; i < W; ++i) {
      for (int64_t l = 0; l < L; ++l) {
        const T xhat = (x[(r + l) * W + i] - mean[r + l]) * rstd[r + l];
        const T a = grad(r + l, i) * gamma[i];
        sum_a[l] += a;
        sum_ax[l] += a * xhat;
      }
    }
    for (int64_t l = 0; l < L; ++l) finish_row(r + l, sum_a[l], sum_ax[l]);
  }
  for (; r < end; ++r) {
    const T* xr = x + r * W;
    const T mu = mean[r], inv = rstd[r];
    T sum_a = T(0), sum_ax = T(0);
    for (int64_t i = 0; i < W; ++i) {
      const T xhat = (xr[i] - mu) * inv;
      const T a = grad(r, i) * gamma[i];
      sum_a += a;
      sum_ax += a * xhat;
    }
    finish_row(r, sum_a, sum_ax);
  }
}

// One parallel task's rows. For float the loops are SMARL_AVX2_CLONES (models/avx2_clones.h):
// compiled for the baseline and for AVX2, the same bits.
SMARL_AVX2_CLONES void normalize_block(const float* x, const float* gamma, const float* beta,
                                       float* y, float* mean, float* rstd, int64_t W, double eps,
                                       bool relu, int64_t begin, int64_t end) {
  normalize_rows(x, gamma, beta, y, mean, rstd, W, eps, relu, begin, end);
}

// relu_out null: no ReLU.
template <typename T>
SMARL_INLINE_INTO_CLONES void normalize_rows_backward_relu_or_not(
    const T* g, const T* x, const T* gamma, const T* mean, const T* rstd, const T* relu_out, T* gx,
    T* partial_gamma, T* partial_beta, int64_t W, int64_t begin, int64_t end) {
  if (relu_out) {
    normalize_rows_backward<T, true>(g, x, gamma, mean, rstd, relu_out, gx, partial_gamma,
                                     partial_beta, W, begin, end);
  } else {
    normalize_rows_backward<T, false>(g, x, gamma, mean, rstd, relu_out, gx, partial_gamma,
                                      partial_beta, W, begin, end);
  }
}

SMARL_AVX2_CLONES void normalize_block_backward(const float* g, const float* x, const float* gamma,
                                                const float* mean, const float* rstd,
                                                const float* relu_out, float* gx,
                                                float* partial_gamma, float* partial_beta,
                                                int64_t W, int64_t begin, int64_t end) {
  normalize_rows_backward_relu_or_not(g, x, gamma, mean, rstd, relu_out, gx, partial_gamma,
                                      partial_beta, W, begin, end);
}

// The same names for double, not cloned (the training loop runs float).
void normalize_block(const double* x, const double* gamma, const double* beta, double* y,
                     double* mean, double* rstd, int64_t W, double eps, bool relu, int64_t begin,
                     int64_t end) {
  normalize_rows(x, gamma, beta, y, mean, rstd, W, eps, relu, begin, end);
}
void normalize_block_backward(const double* g, const double* x, const double* gamma,
                              const double* mean, const double* rstd, const double* relu_out,
                              double* gx, double* partial_gamma, double* partial_beta, int64_t W,
                              int64_t begin, int64_t end) {
  normalize_rows_backward_relu_or_not(g, x, gamma, mean, rstd, relu_out, gx, partial_gamma,
                                      partial_beta, W, begin, end);
}

class LayerNormFunction : public torch::autograd::Function<LayerNormFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& input,
                               const torch::Tensor& weight, const torch::Tensor& bias, double eps,
                               bool relu) {
    const int64_t W = input.size(-1);
    const auto x = input.contiguous().view({-1, W});
    const auto gamma = weight.contiguous(), beta = bias.contiguous();
    const int64_t R = x.size(0);
    auto y = torch::empty_like(x);
    auto mean = torch::empty({R}, x.options()), rstd = torch::empty({R}, x.options());
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "layer_norm", [&] {
      const scalar_t *xp = x.data_ptr<scalar_t>(), *gp = gamma.data_ptr<scalar_t>(),
                     *bp = beta.data_ptr<scalar_t>();
      scalar_t *yp = y.data_ptr<scalar_t>(), *mp = mean.data_ptr<scalar_t>(),
               *rp = rstd.data_ptr<scalar_t>();
      at::parallel_for(0, R, kBlockRows, [&](int64_t begin, int64_t end) {
        normalize_block(xp, gp, bp, yp, mp, rp, W, eps, relu, begin, end);
      });
    });
    // With the ReLU the output is saved too (as LibTorch's relu saves its result).
    ctx->save_for_backward({x, gamma, mean, rstd, relu ? y : torch::Tensor()});
    return {y.view(input.sizes())};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &x = saved[0], &gamma = saved[1], &mean = saved[2], &rstd = saved[3];
    const auto& relu_out = saved[4];
    if (!grads[0].defined()) return {torch::Tensor(), torch::Tensor(), torch::Tensor(), {}, {}};
    const int64_t R = x.size(0), W = x.size(1);
    const auto g = grads[0].contiguous().view({R, W});
    const int64_t blocks = (R + kBlockRows - 1) / kBlockRows;
    auto gx = torch::empty_like(x);
    auto partial = torch::empty({2, std::max<int64_t>(blocks, 1), W}, x.options());
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "layer_norm_backward", [&] {
      const scalar_t *gp = g.data_ptr<scalar_t>(), *xp = x.data_ptr<scalar_t>(),
                     *wp = gamma.data_ptr<scalar_t>(), *mp = mean.data_ptr<scalar_t>(),
                     *rp = rstd.data_ptr<scalar_t>();
      const scalar_t* yp = relu_out.defined() ? relu_out.data_ptr<scalar_t>() : nullptr;
      scalar_t* gxp = gx.data_ptr<scalar_t>();
      scalar_t* pp = partial.data_ptr<scalar_t>();
      const int64_t stride = partial.size(1) * W;
      at::parallel_for(0, blocks, 1, [&](int64_t first, int64_t last) {
        for (int64_t b = first; b < last; ++b) {
          const int64_t begin = b * kBlockRows, end = std::min(R, (b + 1) * kBlockRows);
          scalar_t *partial_gamma = pp + b * W, *partial_beta = pp + stride + b * W;
          if constexpr (std::is_same_v<scalar_t, float>) {
            normalize_block_backward(gp, xp, wp, mp, rp, yp, gxp, partial_gamma, partial_beta, W,
                                     begin, end);
          } else if (yp) {
            normalize_rows_backward<scalar_t, true>(gp, xp, wp, mp, rp, yp, gxp, partial_gamma,
                                                    partial_beta, W, begin, end);
          } else {
            normalize_rows_backward<scalar_t, false>(gp, xp, wp, mp, rp, yp, gxp, partial_gamma,
                                                     partial_beta, W, begin, end);
          }
        }
      });
    });
    // The blocks' partial sums, added in block order (the first block's as it is; no blocks: 0).
    auto grad_gamma = torch::zeros({W}, x.options()), grad_beta = torch::zeros({W}, x.options());
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "layer_norm_parameter_sums", [&] {
      const scalar_t* pp = partial.data_ptr<scalar_t>();
      const int64_t stride = partial.size(1) * W;
      scalar_t *gg = grad_gamma.data_ptr<scalar_t>(), *gb = grad_beta.data_ptr<scalar_t>();
      for (int64_t b = 0; b < blocks; ++b) {
        const scalar_t *pg = pp + b * W, *pb = pp + stride + b * W;
        for (int64_t i = 0; i < W; ++i) {
          gg[i] = b == 0 ? pg[i] : gg[i] + pg[i];
          gb[i] = b == 0 ? pb[i] : gb[i] + pb[i];
        }
      }
    });
    return {gx.view(grads[0].sizes()), grad_gamma, grad_beta, torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

namespace {

torch::Tensor fused_layer_norm(const torch::Tensor& x, const torch::Tensor& weight,
                               const torch::Tensor& bias, double eps, bool relu) {
  const int64_t W = x.size(-1);
  SMARL_CHECK(x.dim() >= 1 && weight.dim() == 1 && weight.size(0) == W && bias.dim() == 1 &&
                  bias.size(0) == W,
              "layer_norm expects x [...,W], weight [W], bias [W]; got "
                  << x.sizes() << ", " << weight.sizes() << ", " << bias.sizes());
  if (!x.device().is_cpu()) {
    const auto y = torch::layer_norm(x, {W}, weight, bias, eps);
    return relu ? torch::relu(y) : y;
  }
  SMARL_CHECK(weight.scalar_type() == x.scalar_type() && bias.scalar_type() == x.scalar_type(),
              "layer_norm: x, weight and bias of one floating type");
  return LayerNormFunction::apply(x, weight, bias, eps, relu)[0];
}

}  // namespace

torch::Tensor layer_norm(const torch::Tensor& x, const torch::Tensor& weight,
                         const torch::Tensor& bias, double eps) {
  return fused_layer_norm(x, weight, bias, eps, /*relu=*/false);
}

torch::Tensor layer_norm_relu(const torch::Tensor& x, const torch::Tensor& weight,
                              const torch::Tensor& bias, double eps) {
  return fused_layer_norm(x, weight, bias, eps, /*relu=*/true);
}

LayerNormImpl::LayerNormImpl(int64_t width, double eps) : eps_(eps) {
  weight = register_parameter("weight", torch::ones({width}));
  bias = register_parameter("bias", torch::zeros({width}));
}

torch::Tensor LayerNormImpl::forward(const torch::Tensor& x) {
  return layer_norm(x, weight, bias, eps_);
}

torch::Tensor LayerNormImpl::forward_relu(const torch::Tensor& x) {
  return layer_norm_relu(x, weight, bias, eps_);
}

}  // namespace smarl::models
