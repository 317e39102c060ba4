#include "algos/adam_step.h"

#include <cmath>

#include "core/errors.h"

namespace smarl::algos {

namespace {

// The roundings of LibTorch's CPU kernels (their AVX2 / AVX-512 builds, the ones it runs where the
// CPU has them): add_(g, 1 − β1) and addcmul_(g, g, 1 − β2) fuse their last multiply and add
// (m β1 + (1 − β1) g, v β2 + ((1 − β2) g) g), addcdiv_ computes p + ((−step) m) / denom. Bitwise
// equal to LibTorch's Adam there (test AdamStep.NetworkOptimizerStepsAsLibTorchsAdam checks it to
// float rounding, which covers its non-vectorised build too).
template <typename T>
inline __attribute__((always_inline)) void update(T* __restrict p, T* __restrict g, T* __restrict m,
                                                  T* __restrict v, int64_t n,
                                                  const AdamStepConfig& c, int64_t step) {
  // The scalars as LibTorch's ops take them: each converted to the tensor's type once.
  const double bias_correction1 = 1.0 - std::pow(c.beta1, static_cast<double>(step));
  const double bias_correction2 = 1.0 - std::pow(c.beta2, static_cast<double>(step));
  const T beta1 = static_cast<T>(c.beta1), beta2 = static_cast<T>(c.beta2);
  const T one_minus_beta1 = static_cast<T>(1.0 - c.beta1);
  const T one_minus_beta2 = static_cast<T>(1.0 - c.beta2);
  const T sqrt_bias_correction2 = static_cast<T>(std::sqrt(bias_correction2));
  const T eps = static_cast<T>(c.eps);
  const T minus_step_size = static_cast<T>(-(c.lr / bias_correction1));
  const T scale = static_cast<T>(c.grad_scale);
  const bool scaled = c.grad_scale != 1.0;
  for (int64_t i = 0; i < n; ++i) {
    const T gi = scaled ? g[i] * scale : g[i];
    g[i] = gi;
    const T mi = std::fma(one_minus_beta1, gi, m[i] * beta1);
    const T vi = std::fma(one_minus_beta2 * gi, gi, v[i] * beta2);
    m[i] = mi;
    v[i] = vi;
    p[i] = p[i] + (minus_step_size * mi) / (std::sqrt(vi) / sqrt_bias_correction2 + eps);
  }
}

template <typename T>
void update_portable(T* p, T* g, T* m, T* v, int64_t n, const AdamStepConfig& c, int64_t step) {
  update(p, g, m, v, n, c, step);
}

#if defined(__x86_64__) && defined(__GNUC__)
// The same loop where std::fma is one instruction rather than a call into libm (a build without
// -mfma); the results are equal, fma being exactly rounded either way.
template <typename T>
__attribute__((target("fma"))) void update_fma(T* p, T* g, T* m, T* v, int64_t n,
                                               const AdamStepConfig& c, int64_t step) {
  update(p, g, m, v, n, c, step);
}

template <typename T>
void update_dispatch(T* p, T* g, T* m, T* v, int64_t n, const AdamStepConfig& c, int64_t step) {
  static const bool has_fma = __builtin_cpu_supports("fma");
  if (has_fma) return update_fma(p, g, m, v, n, c, step);
  update_portable(p, g, m, v, n, c, step);
}
#else
template <typename T>
void update_dispatch(T* p, T* g, T* m, T* v, int64_t n, const AdamStepConfig& c, int64_t step) {
  update_portable(p, g, m, v, n, c, step);
}
#endif

}  // namespace

void adam_step(torch::Tensor& param, torch::Tensor& grad, torch::optim::AdamParamState& state,
               const AdamStepConfig& config) {
  SMARL_CHECK(param.device().is_cpu() && param.is_contiguous(),
              "adam_step takes a contiguous CPU parameter");
  SMARL_CHECK(param.scalar_type() == torch::kFloat32 || param.scalar_type() == torch::kFloat64,
              "adam_step takes float32 or float64 parameters, got " << param.scalar_type());
  SMARL_CHECK(grad.defined() && grad.sizes() == param.sizes() &&
                  grad.scalar_type() == param.scalar_type() && grad.device().is_cpu() &&
                  grad.is_contiguous(),
              "adam_step: the gradient must be a contiguous CPU tensor of the parameter's shape "
                  << param.sizes() << " and type");
  if (!state.exp_avg().defined()) {
    state.exp_avg(torch::zeros_like(param, torch::MemoryFormat::Preserve));
    state.exp_avg_sq(torch::zeros_like(param, torch::MemoryFormat::Preserve));
  }
  auto& m = state.exp_avg();
  auto& v = state.exp_avg_sq();
  SMARL_CHECK(m.is_contiguous() && v.is_contiguous() && m.sizes() == param.sizes() &&
                  v.sizes() == param.sizes(),
              "adam_step: Adam's moments do not match the parameter " << param.sizes());
  state.step(state.step() + 1);
  AT_DISPATCH_FLOATING_TYPES(param.scalar_type(), "adam_step", [&] {
    update_dispatch<scalar_t>(param.data_ptr<scalar_t>(), grad.data_ptr<scalar_t>(),
                              m.data_ptr<scalar_t>(), v.data_ptr<scalar_t>(), param.numel(), config,
                              state.step());
  });
  // A raw write is not an op: move the version counters as an in-place op would, so that what
  // watches them (the GraphTransformer's kept weight products) sees the new weights.
  for (const auto* written : {&param, &grad, &m, &v}) {
    written->unsafeGetTensorImpl()->bump_version();
  }
}

}  // namespace smarl::algos
