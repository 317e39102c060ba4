// Helpers of the model tests: random graphs of a given shape and a finite-difference gradient
// check (LibTorch's C++ API has no gradcheck).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include <torch/torch.h>

#include "core/graph.h"

namespace smarl::models::testing {

// Random graph: normal node and edge features, random senders over all V nodes, each slot real
// with probability `density`; agent rows listed in `isolated` have every slot masked.
inline core::GraphBatch random_graph(const core::GraphShape& s, torch::Dtype dtype,
                                     double density = 0.7, std::vector<int64_t> isolated = {}) {
  core::GraphBatch g;
  const auto options = torch::TensorOptions().dtype(dtype);
  g.nodes = torch::randn({s.num_envs, s.num_nodes, s.node_dim}, options);
  g.node_type = torch::full({s.num_envs, s.num_nodes},
                            static_cast<int64_t>(core::NodeType::kLidarHit), torch::kInt64);
  g.node_type.narrow(1, 0, s.num_agents).fill_(static_cast<int64_t>(core::NodeType::kAgent));
  g.senders =
      torch::randint(0, s.num_nodes, {s.num_envs, s.num_agents, s.num_slots}, torch::kInt64);
  g.edges = torch::randn({s.num_envs, s.num_agents, s.num_slots, s.edge_dim}, options);
  g.mask = torch::rand({s.num_envs, s.num_agents, s.num_slots}) < density;
  for (int64_t agent : isolated) g.mask.select(1, agent).fill_(false);
  return g;
}

// The LidarSpread shape of spec/algos.md §5 with dense slots: V = 31, N = 3, K = 3 + 3 + 8, F = 7,
// E = 4.
inline core::GraphShape lidar_spread_shape(int64_t num_envs) {
  return core::GraphShape{num_envs, 31, 3, 14, 7, 4};
}

// Largest |autograd - central difference| / max(1, |central difference|) of d f / d x over every
// element of x (double precision). f must return a scalar.
inline double gradcheck_error(const std::function<torch::Tensor(const torch::Tensor&)>& f,
                              torch::Tensor x, double eps = 1e-6) {
  x = x.detach().clone().set_requires_grad(true);
  const auto analytic = torch::autograd::grad({f(x)}, {x})[0].contiguous();
  auto flat = x.detach().clone().contiguous();
  auto values = flat.view({-1});
  double worst = 0.0;
  torch::NoGradGuard no_grad;
  for (int64_t i = 0; i < values.numel(); ++i) {
    const double original = values[i].item<double>();
    values[i].fill_(original + eps);
    const double plus = f(flat).item<double>();
    values[i].fill_(original - eps);
    const double minus = f(flat).item<double>();
    values[i].fill_(original);
    const double numeric = (plus - minus) / (2 * eps);
    const double error = std::abs(analytic.view({-1})[i].item<double>() - numeric) /
                         std::max(1.0, std::abs(numeric));
    worst = std::max(worst, error);
  }
  return worst;
}

// The same for a parameter of a module: loss() reads the parameter, which is perturbed in place.
inline double parameter_gradcheck_error(const std::function<torch::Tensor()>& loss,
                                        torch::Tensor parameter, double eps = 1e-6) {
  const auto analytic = torch::autograd::grad({loss()}, {parameter})[0].contiguous().view({-1});
  torch::NoGradGuard no_grad;
  auto values = parameter.view({-1});
  double worst = 0.0;
  for (int64_t i = 0; i < values.numel(); ++i) {
    const double original = values[i].item<double>();
    values[i].fill_(original + eps);
    const double plus = loss().item<double>();
    values[i].fill_(original - eps);
    const double minus = loss().item<double>();
    values[i].fill_(original);
    const double numeric = (plus - minus) / (2 * eps);
    worst = std::max(
        worst, std::abs(analytic[i].item<double>() - numeric) / std::max(1.0, std::abs(numeric)));
  }
  return worst;
}

inline int64_t count_parameters(const torch::nn::Module& module) {
  int64_t total = 0;
  for (const auto& p : module.parameters()) total += p.numel();
  return total;
}

}  // namespace smarl::models::testing
