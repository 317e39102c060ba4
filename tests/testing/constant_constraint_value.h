// Sets the output layer of an algorithm's constraint value network (Vh; the last two of its
// parameters, out.weight and out.bias) to weights 0 and bias c, so V_h ≡ c on every state: the
// update-wiring tests then know every Vh value without running the network.
#pragma once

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

}  // namespace smarl::testing
