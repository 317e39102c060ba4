#include "algos/adam_step.h"

#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>

#include "algos/network_optimizer.h"
#include "core/errors.h"

namespace smarl::algos {
namespace {

// Two steps by hand, lr 0.1, β 0.9 / 0.999, eps 1e-8, gradient 2 then 1, clipped by 0.5:
// step 1: g = 1, m = 0.1, v = 0.001, m̂ = 1, v̂ = 1 → p = 1 − 0.1 · 1/(1 + 1e-8);
// step 2: g = 0.5, m = 0.09 + 0.05 = 0.14, v = 0.000999 + 0.00025 = 0.001249,
//         m̂ = 0.14/0.19, v̂ = 0.001249/0.001999 → p −= 0.1 · m̂/(√v̂ + 1e-8).
TEST(AdamStep, TwoStepsEqualTheHandComputedUpdateAndWriteTheClippedGradient) {
  auto p = torch::ones({1}, torch::kFloat64);
  torch::optim::AdamParamState state;
  AdamStepConfig config;
  config.lr = 0.1;
  config.grad_scale = 0.5;
  auto g = torch::full({1}, 2.0, torch::kFloat64);
  adam_step(p, g, state, config);
  EXPECT_EQ(state.step(), 1);
  EXPECT_DOUBLE_EQ(g.item<double>(), 1.0);
  const double p1 = 1.0 - 0.1 / (1.0 + 1e-8);
  EXPECT_NEAR(p.item<double>(), p1, 1e-15);
  g = torch::full({1}, 1.0, torch::kFloat64);
  adam_step(p, g, state, config);
  const double m_hat = 0.14 / (1 - 0.81), v_hat = 0.001249 / (1 - 0.999 * 0.999);
  EXPECT_NEAR(p.item<double>(), p1 - 0.1 * m_hat / (std::sqrt(v_hat) + 1e-8), 1e-12);
  EXPECT_NEAR(state.exp_avg().item<double>(), 0.14, 1e-15);
  EXPECT_NEAR(state.exp_avg_sq().item<double>(), 0.001249, 1e-15);
  EXPECT_EQ(state.step(), 2);
}

// Whether LibTorch runs its vectorised CPU kernels here (x86 with AVX2 and FMA, no
// ATEN_CPU_CAPABILITY override), whose roundings adam_step reproduces bit for bit.
bool libtorch_kernels_fuse() {
#if defined(__x86_64__) && defined(__GNUC__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
         std::getenv("ATEN_CPU_CAPABILITY") == nullptr;
#else
  return false;
#endif
}

// The same parameters stepped by LibTorch's Adam and by NetworkOptimizer (which uses adam_step
// on CPU) through 20 steps of random gradients, some clipped: bitwise equal where LibTorch's
// kernels are vectorised, else equal to float rounding; the same state under the same keys.
TEST(AdamStep, NetworkOptimizerStepsAsLibTorchsAdam) {
  const bool bitwise = libtorch_kernels_fuse();
  torch::manual_seed(3);
  const auto w0 = torch::randn({37, 29}), b0 = torch::randn({29});
  auto w = w0.clone().requires_grad_(), b = b0.clone().requires_grad_();
  auto w_ref = w0.clone().requires_grad_(), b_ref = b0.clone().requires_grad_();
  NetworkOptimizerConfig config;
  config.lr = 1e-2;
  config.max_grad_norm = 2.0;
  NetworkOptimizer optimizer({w, b}, config);
  torch::optim::Adam reference({w_ref, b_ref},
                               torch::optim::AdamOptions(1e-2).betas({0.9, 0.999}).eps(1e-8));
  int clipped = 0;
  for (int step = 0; step < 20; ++step) {
    // Every third loss large (its gradient clipped), the others small.
    const auto x = torch::randn({8, 37});
    const double weight = step % 3 == 0 ? 1.0 : 1e-3;
    optimizer.backward(weight * torch::tanh(x.matmul(w) + b).pow(2).sum());
    const auto info = optimizer.step();
    reference.zero_grad();
    (weight * torch::tanh(x.matmul(w_ref) + b_ref).pow(2).sum()).backward();
    {
      torch::NoGradGuard no_grad;
      if (info.grad_norm > config.max_grad_norm) {
        ++clipped;
        w_ref.grad().mul_(config.max_grad_norm / info.grad_norm);
        b_ref.grad().mul_(config.max_grad_norm / info.grad_norm);
      }
    }
    reference.step();
    if (bitwise) {
      ASSERT_TRUE(torch::equal(w, w_ref)) << "step " << step;
      ASSERT_TRUE(torch::equal(b, b_ref)) << "step " << step;
    } else {
      ASSERT_TRUE(torch::allclose(w, w_ref, 1e-5, 1e-6)) << "step " << step;
      ASSERT_TRUE(torch::allclose(b, b_ref, 1e-5, 1e-6)) << "step " << step;
    }
  }
  EXPECT_EQ(clipped, 7);
  for (const auto& [p, p_ref] : {std::pair{w, w_ref}, std::pair{b, b_ref}}) {
    const auto& state = static_cast<torch::optim::AdamParamState&>(
        *optimizer.adam().state().at(c10::guts::to_string(p.unsafeGetTensorImpl())));
    const auto& ref = static_cast<torch::optim::AdamParamState&>(
        *reference.state().at(c10::guts::to_string(p_ref.unsafeGetTensorImpl())));
    EXPECT_EQ(state.step(), 20);
    EXPECT_EQ(ref.step(), 20);
    if (bitwise) {
      EXPECT_TRUE(torch::equal(state.exp_avg(), ref.exp_avg()));
      EXPECT_TRUE(torch::equal(state.exp_avg_sq(), ref.exp_avg_sq()));
    } else {
      EXPECT_TRUE(torch::allclose(state.exp_avg(), ref.exp_avg(), 1e-5, 1e-7));
      EXPECT_TRUE(torch::allclose(state.exp_avg_sq(), ref.exp_avg_sq(), 1e-5, 1e-9));
    }
  }
}

// LibTorch's zero_grad leaves zeros, so a parameter that once had a gradient keeps stepping on its
// momentum when a later loss does not reach it; one that never had a gradient never moves. The
// optimiser's zero_grad drops the gradients instead: the same steps.
TEST(AdamStep, AParameterALossDoesNotReachStepsAsAfterLibTorchsZeroGrad) {
  auto a = torch::ones({2}, torch::requires_grad()),
       never = torch::ones({2}, torch::requires_grad());
  auto a_ref = torch::ones({2}, torch::requires_grad());
  auto never_ref = torch::ones({2}, torch::requires_grad());
  NetworkOptimizerConfig config;
  config.lr = 0.1;
  NetworkOptimizer optimizer({a, never}, config);
  torch::optim::Adam reference({a_ref, never_ref}, torch::optim::AdamOptions(0.1));
  const auto b = torch::ones({1}, torch::requires_grad());
  for (int step = 0; step < 3; ++step) {
    // Step 0 reaches a; steps 1 and 2 reach neither parameter (b only).
    optimizer.backward(step == 0 ? a.sum() : b.sum());
    optimizer.step();
    reference.zero_grad();
    (step == 0 ? a_ref.sum() : b.sum()).backward();
    reference.step();
    ASSERT_TRUE(torch::allclose(a, a_ref, 0.0, 1e-7)) << "step " << step;
  }
  // By hand: 1 − 0.1 (step 0: m̂ = v̂ = 1), then with g = 0 m = 0.09, v = 0.000999 →
  // − 0.1 · (0.09/0.19)/√(0.000999/0.001999) = −0.0670, then m = 0.081, v = 0.000998 → −0.0518.
  EXPECT_NEAR(a[0].item<float>(), 0.781199, 2e-6);
  EXPECT_TRUE(torch::equal(never, torch::ones({2})));
  EXPECT_TRUE(torch::equal(never_ref, torch::ones({2})));
}

// A raw write moves the version counter, as an in-place op would (the GraphTransformer's kept
// weight products watch it).
TEST(AdamStep, MovesTheParametersVersionAndRefusesAMismatchedGradient) {
  auto p = torch::zeros({3});
  auto g = torch::ones({3});
  torch::optim::AdamParamState state;
  const auto version = p._version();
  adam_step(p, g, state, AdamStepConfig{});
  EXPECT_GT(p._version(), version);
  auto wrong = torch::ones({4});
  EXPECT_THROW(adam_step(p, wrong, state, AdamStepConfig{}), core::InternalError);
  auto half = torch::ones({3}, torch::kFloat16);
  auto p_half = torch::zeros({3}, torch::kFloat16);
  EXPECT_THROW(adam_step(p_half, half, state, AdamStepConfig{}), core::InternalError);
}

}  // namespace
}  // namespace smarl::algos
