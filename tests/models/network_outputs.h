// The three networks (default configs, LidarSpread sizes) on fixed inputs: their outputs and the
// gradients of one scalar of them (each parameter's sum, sum of magnitudes and first values), as
// JSON. tests/data/network_outputs.json holds what this
// computed at cd6aaea, the binary issue 21's kernels started from (this header compiled against
// that commit's libraries); NetworkOutputs.EqualTheStartOfTheFusedKernels compares today's.
// Only APIs both versions have.
#pragma once

#include <torch/torch.h>
#include <nlohmann/json.hpp>

#include "core/graph.h"
#include "models/agent_value_net.h"
#include "models/global_value_net.h"
#include "models/policy.h"

namespace smarl::models::testing {

// B LidarSpread-shaped graphs (V 31, N 3, K 14: slots 0-2 the agents, 3-5 the goals, 6-13 agent
// i's hit nodes 6 + 8i .. 13 + 8i, node 30 the pad), random features and masks from the current
// LibTorch generator. The layout of tools/cli/bench_models.cc's graphs, written out here because
// this header must also compile against cd6aaea to regenerate the stored outputs.
inline core::GraphBatch fixed_lidar_spread_graphs(int64_t B) {
  const int64_t V = 31, N = 3, K = 14;
  core::GraphBatch g;
  g.nodes = torch::randn({B, V, 7});
  g.node_type = torch::full({B, V}, static_cast<int64_t>(core::NodeType::kLidarHit), torch::kInt64);
  g.node_type.narrow(1, 0, N).fill_(static_cast<int64_t>(core::NodeType::kAgent));
  g.node_type.narrow(1, N, N).fill_(static_cast<int64_t>(core::NodeType::kGoal));
  g.node_type.select(1, V - 1).fill_(static_cast<int64_t>(core::NodeType::kPad));
  auto senders = torch::empty({N, K}, torch::kInt64);
  for (int64_t i = 0; i < N; ++i) {
    for (int64_t k = 0; k < 6; ++k) senders[i][k] = k;
    for (int64_t k = 0; k < 8; ++k) senders[i][6 + k] = 6 + 8 * i + k;
  }
  g.senders = senders.unsqueeze(0).expand({B, N, K}).contiguous();
  g.edges = torch::randn({B, N, K, 4});
  g.mask = torch::rand({B, N, K}) < 0.7;
  return g;
}

inline std::vector<double> values_of(const torch::Tensor& t) {
  const auto flat = t.detach().to(torch::kFloat64).contiguous().view({-1});
  return std::vector<double>(flat.data_ptr<double>(), flat.data_ptr<double>() + flat.numel());
}

// A gradient's sum, its sum of magnitudes and its first eight values.
inline nlohmann::json gradient_summary(const torch::Tensor& g) {
  const auto flat = g.detach().to(torch::kFloat64).contiguous().view({-1});
  return {{"sum", flat.sum().item<double>()},
          {"abs_sum", flat.abs().sum().item<double>()},
          {"first", values_of(flat.narrow(0, 0, std::min<int64_t>(8, flat.numel())))}};
}

inline nlohmann::json network_outputs() {
  torch::manual_seed(2112);
  const GraphDims dims{7, 4};
  TanhGaussianPolicy actor(PolicyConfig{}, PolicyDims{dims, 2});
  GlobalValueNet vl(GlobalValueConfig{}, dims);
  AgentValueNet vh(AgentValueConfig{}, dims, 2);
  const int64_t B = 5;
  const auto graph = fixed_lidar_spread_graphs(B);
  const auto actions = torch::rand({B, 3, 2}) * 1.8 - 0.9;
  const auto carry = torch::randn({B, 3, 64}) * 0.3;
  const auto policy = actor->evaluate(graph, actor->initial_state(B, 3), actions);
  const auto low = vl->forward(graph, vl->initial_state(B)).value;
  const auto high = vh->forward_with_carry(graph, carry).value;
  (policy.log_prob.sum() + policy.entropy.sum() + low.sum() + high.sum()).backward();
  nlohmann::json out;
  out["log_prob"] = values_of(policy.log_prob);
  out["entropy"] = values_of(policy.entropy);
  out["mean"] = values_of(policy.mean);
  out["Vl"] = values_of(low);
  out["Vh"] = values_of(high);
  nlohmann::json grads;
  for (const auto& [prefix, module] :
       {std::pair<std::string, torch::nn::Module*>{"actor", actor.get()},
        {"Vl", vl.get()},
        {"Vh", vh.get()}}) {
    for (const auto& p : module->named_parameters()) {
      if (p.value().grad().defined()) {
        grads[prefix + "." + p.key()] = gradient_summary(p.value().grad());
      }
    }
  }
  out["gradients"] = grads;
  return out;
}

}  // namespace smarl::models::testing
