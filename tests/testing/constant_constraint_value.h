// Sets the output layer of an algorithm's constraint value network (Vh; the last two of its
// parameters, out.weight and out.bias) to weights 0 and bias c, so V_h ≡ c on every state: the
// update-wiring tests then know every Vh value without running the network, and compute its
// targets by hand (full_length_backups).
#pragma once

#include <algorithm>
#include <cstdint>

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace smarl::testing {

template <class Algo>
void set_constraint_value_to(Algo& algo, double c, int64_t num_costs) {
  auto params = algo.parameters();
  torch::NoGradGuard no_grad;
  ASSERT_EQ(params.back().sizes(), torch::IntArrayRef({num_costs}));  // out.bias
  params[params.size() - 2].zero_();                                   // out.weight
  params.back().fill_(c);
}

// The dec-OCP targets with λ = 1 (spec/algos.md §3.1), by hand for one cost component:
// G(T) = V_h(x_T), G(t) = max(h_t, (1−γ)·h_t + γ·G(t+1)). With λ = 1 no other value of V_h enters.
// h [T,B,N,1], final_value [B,N] -> G [T,B,N] (float64).
inline torch::Tensor full_length_backups(const torch::Tensor& h, const torch::Tensor& final_value,
                                         double gamma) {
  const auto costs = h.to(torch::kFloat64);
  const auto last = final_value.to(torch::kFloat64);
  const int64_t T = costs.size(0), B = costs.size(1), N = costs.size(2);
  auto g = torch::empty({T, B, N}, torch::kFloat64);
  for (int64_t b = 0; b < B; ++b) {
    for (int64_t i = 0; i < N; ++i) {
      double next = last[b][i].item<double>();
      for (int64_t t = T - 1; t >= 0; --t) {
        const double ht = costs[t][b][i][0].item<double>();
        next = std::max(ht, (1 - gamma) * ht + gamma * next);
        g[t][b][i] = next;
      }
    }
  }
  return g;
}

// The same with V_h ≡ c: G(T) = c.
inline torch::Tensor full_length_backups(const torch::Tensor& h, double c, double gamma) {
  return full_length_backups(h, torch::full({h.size(1), h.size(2)}, c, torch::kFloat64), gamma);
}

}  // namespace smarl::testing
