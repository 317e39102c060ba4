#include "algos/dec_ocp_gae.h"

#include <cmath>

#include <gtest/gtest.h>

namespace smarl::algos {
namespace {

torch::Tensor t64(std::vector<double> values, std::vector<int64_t> shape) {
  return torch::tensor(values, torch::kFloat64).reshape(shape);
}

// 2 agents x 3 steps x 2 costs, γ = 0.9, λ = 0.5. The expected values were worked out with exact
// fractions from the closed form Q(t) = (1-λ)Σ_{k<n} λ^{k-1} G^(k) + λ^{n-1} G^(n); e.g. the last
// step of agent 0: max(h, (1-γ)·max_c h + γ·Vh(x_3)) = max(-0.9, 0.1·(-0.7) + 0.9·0.1) = 0.02.
TEST(DecOcpGae, HandComputedTwoAgentsThreeStepsTwoCosts) {
  const auto h = t64({-0.5, 0.6, -0.8, -0.9,  //
                      0.7, -0.5, -0.6, 0.8,   //
                      -0.9, -0.7, 0.5, -0.5},
                     {1, 3, 2, 2});
  const auto l = t64({0.1, -0.2, 0.3}, {1, 3});
  const auto vh = t64({-0.3, 0.1, -0.5, -0.2,  //
                       0.4, -0.1, -0.4, 0.3,   //
                       -0.5, -0.3, 0.2, -0.1,  //
                       0.1, -0.4, 0.6, -0.7},
                      {1, 4, 2, 2});
  const auto vl = t64({0.5, -0.2, 0.3, 1.0}, {1, 4});
  const auto targets = compute_dec_ocp_gae(h, l, vh, vl, GaeConfig{0.9, 0.5});
  const std::vector<double> ql = {0.22375, 0.475, 1.2};
  const std::vector<double> qh = {0.555, 0.6, -0.064025, 0.415,  //
                                  0.7, -0.2585, 0.4355, 0.8,      //
                                  0.02, -0.43, 0.59, -0.5};
  for (int t = 0; t < 3; ++t) EXPECT_NEAR(targets.ql[0][t].item<double>(), ql[t], 1e-12) << t;
  const auto flat = targets.qh.reshape({-1});
  for (int k = 0; k < 12; ++k) EXPECT_NEAR(flat[k].item<double>(), qh[k], 1e-12) << k;
}

// The naive O(T²) evaluation of the closed form, straight from its definition.
void naive_targets(const torch::Tensor& h, const torch::Tensor& l, const torch::Tensor& vh,
                   const torch::Tensor& vl, double g, double lam, torch::Tensor& qh,
                   torch::Tensor& ql) {
  const int64_t B = h.size(0), T = h.size(1), N = h.size(2), H = h.size(3);
  auto ha = h.accessor<double, 4>();
  auto la = l.accessor<double, 2>();
  auto vha = vh.accessor<double, 4>();
  auto vla = vl.accessor<double, 2>();
  qh = torch::zeros_like(h);
  ql = torch::zeros_like(l);
  auto qha = qh.accessor<double, 4>();
  auto qla = ql.accessor<double, 2>();
  for (int64_t b = 0; b < B; ++b) {
    for (int64_t t = 0; t < T; ++t) {
      const int64_t n = T - t;
      // G^(k)(t) for k = 1..n, computed from the bootstrap at t+k backwards.
      double q_l = 0;
      for (int64_t k = 1; k <= n; ++k) {
        double g_l = vla[b][t + k];
        for (int64_t s = t + k - 1; s >= t; --s) g_l = la[b][s] + g * g_l;
        q_l += (k < n ? (1 - lam) * std::pow(lam, k - 1) : std::pow(lam, n - 1)) * g_l;
      }
      qla[b][t] = q_l;
      for (int64_t i = 0; i < N; ++i) {
        for (int64_t c = 0; c < H; ++c) {
          double q_h = 0;
          for (int64_t k = 1; k <= n; ++k) {
            double g_h = vha[b][t + k][i][c];
            for (int64_t s = t + k - 1; s >= t; --s) {
              double m = ha[b][s][i][0];
              for (int64_t cc = 1; cc < H; ++cc) m = std::max(m, ha[b][s][i][cc]);
              g_h = std::max(ha[b][s][i][c], (1 - g) * m + g * g_h);
            }
            q_h += (k < n ? (1 - lam) * std::pow(lam, k - 1) : std::pow(lam, n - 1)) * g_h;
          }
          qha[b][t][i][c] = q_h;
        }
      }
    }
  }
}

TEST(DecOcpGae, MatchesNaiveClosedFormOnRandomInputs) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(123);
  const int64_t B = 3, T = 17, N = 4, H = 3;
  const auto opts = torch::TensorOptions().dtype(torch::kFloat64);
  const auto h = torch::rand({B, T, N, H}, gen, opts) * 2 - 1;
  const auto l = torch::randn({B, T}, gen, opts);
  const auto vh = torch::rand({B, T + 1, N, H}, gen, opts) * 2 - 1;
  const auto vl = torch::randn({B, T + 1}, gen, opts);
  torch::Tensor qh, ql;
  naive_targets(h, l, vh, vl, 0.99, 0.95, qh, ql);
  const auto targets = compute_dec_ocp_gae(h, l, vh, vl, GaeConfig{0.99, 0.95});
  EXPECT_LT((targets.qh - qh).abs().max().item<double>(), 1e-12);
  EXPECT_LT((targets.ql - ql).abs().max().item<double>(), 1e-12);
  // float32 inputs give the same targets to float precision.
  const auto f32 = compute_dec_ocp_gae(h.to(torch::kFloat32), l.to(torch::kFloat32),
                                       vh.to(torch::kFloat32), vl.to(torch::kFloat32),
                                       GaeConfig{0.99, 0.95});
  EXPECT_EQ(f32.qh.scalar_type(), torch::kFloat32);
  EXPECT_LT((f32.qh.to(torch::kFloat64) - qh).abs().max().item<double>(), 1e-5);
}

TEST(DecOcpGae, LambdaOneIsTheFullBackupAndLambdaZeroTheOneStep) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(5);
  const auto opts = torch::TensorOptions().dtype(torch::kFloat64);
  const auto h = torch::rand({1, 6, 2, 2}, gen, opts) - 0.5;
  const auto l = torch::randn({1, 6}, gen, opts);
  const auto vh = torch::rand({1, 7, 2, 2}, gen, opts) - 0.5;
  const auto vl = torch::randn({1, 7}, gen, opts);
  // λ = 0: Q(t) = one-step backup bootstrapped at t + 1.
  const auto one_step = compute_dec_ocp_gae(h, l, vh, vl, GaeConfig{0.9, 0.0});
  const auto m = std::get<0>(h.max(-1, true));
  const auto expected_h = torch::maximum(h, 0.1 * m + 0.9 * vh.narrow(1, 1, 6));
  EXPECT_LT((one_step.qh - expected_h).abs().max().item<double>(), 1e-12);
  EXPECT_LT((one_step.ql - (l + 0.9 * vl.narrow(1, 1, 6))).abs().max().item<double>(), 1e-12);
  // λ = 1: the Monte-Carlo return bootstrapped at T.
  const auto full = compute_dec_ocp_gae(h, l, vh, vl, GaeConfig{0.9, 1.0});
  double ret = vl[0][6].item<double>();
  for (int t = 5; t >= 0; --t) {
    ret = l[0][t].item<double>() + 0.9 * ret;
    EXPECT_NEAR(full.ql[0][t].item<double>(), ret, 1e-12);
  }
}

}  // namespace
}  // namespace smarl::algos
