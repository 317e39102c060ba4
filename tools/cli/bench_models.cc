// smarl bench models: forward and forward+backward throughput of the actor, Vl and Vh (DGPPO's) on
// random LidarSpread-shaped graphs (spec/algos.md §5: V 31, N 3, F 7, E 4; dense slots K = 3 agents
// + 3 goals + 8 own LiDAR hits = 14), with the GFLOP/s this implies and the machine's measured
// matrix-multiply GFLOP/s beside it. Forward+backward is counted as 3x the forward FLOPs.
// --network keeps only the named networks; --profile N adds, per network and batch, the N costliest
// ops of four profiled forward+backward passes (experiments/op_profile.h), so one network's
// profile can be read without the others'.
#include <algorithm>
#include <iostream>
#include <memory>

#include <torch/torch.h>

#include "core/blas_kernels.h"
#include "core/blas_threads.h"
#include "experiments/op_profile.h"
#include "models/agent_value_net.h"
#include "models/global_value_net.h"
#include "models/policy.h"
#include "tools/bench/bench_runner.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {

struct ModelsOptions {
  std::vector<int> batches = {4096};
  int threads = 0;  // 0: LibTorch's default
  double min_time_s = 2.0;
  double density = 0.7;  // fraction of real slots
  std::vector<std::string> networks;  // empty: all three
  int profile_top = 0;                // > 0: each network's costliest ops of a forward+backward
};

constexpr int kProfiledPasses = 4;

// B graphs with the LidarSpread slot layout: slots 0-2 the agents, 3-5 the goals, 6-13 agent i's
// own hit nodes 6 + 8i .. 13 + 8i; node 30 is the pad node. Features are random normals.
core::GraphBatch lidar_spread_graphs(int64_t B, double density) {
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
  g.mask = torch::rand({B, N, K}) < density;
  return g;
}

struct Network {
  std::string name;
  int64_t macs_per_graph;
  std::shared_ptr<torch::nn::Module> module;
  std::function<torch::Tensor()> forward;  // a scalar to differentiate
};

}  // namespace

Command add_bench_models(CLI::App& bench) {
  auto options = std::make_shared<ModelsOptions>();
  CLI::App* app = bench.add_subcommand(
      "models", "Actor / Vl / Vh graphs/s and GFLOP/s on LidarSpread-shaped graphs");
  app->add_option("--batch", options->batches, "Graphs per forward (repeatable)")
      ->check(CLI::Range(1, 1 << 20));
  app->add_option("--threads", options->threads, "Intra-op threads (0: LibTorch's default)")
      ->check(CLI::Range(0, 1024));
  app->add_option("--min-time", options->min_time_s, "Seconds per case")
      ->check(CLI::Range(0.0, 3600.0));
  app->add_option("--density", options->density, "Fraction of real neighbour slots")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option("--network", options->networks,
                  "Only these networks (repeatable; default all), e.g. to profile one")
      ->check(CLI::IsMember({"actor", "Vl", "Vh"}));
  app->add_option("--profile", options->profile_top,
                  "Add each network's N costliest ops by self time over 4 forward+backward "
                  "passes at each batch (LibTorch's profiler; 0: none)")
      ->check(CLI::Range(0, 1000));
  return {
      app, [options](Registries&) {
        if (options->threads > 0) torch::set_num_threads(options->threads);
        core::limit_blas_threads(1);  // as training runs them (core/blas_threads.h)
        torch::manual_seed(0);
        const models::GraphDims dims{7, 4};
        models::TanhGaussianPolicy actor(models::PolicyConfig{}, models::PolicyDims{dims, 2});
        models::GlobalValueNet vl(models::GlobalValueConfig{}, dims);
        models::AgentValueNet vh(models::AgentValueConfig{}, dims, 2);
        const core::GraphShape shape{1, 31, 3, 14, 7, 4};
        nlohmann::json rows = nlohmann::json::array();
        nlohmann::json profiles = nlohmann::json::array();
        for (int batch : options->batches) {
          const auto graph = lidar_spread_graphs(batch, options->density);
          const auto actor_state = actor->initial_state(batch, 3);
          const auto actions = torch::rand({batch, 3, 2}) * 1.8 - 0.9;
          const auto vl_state = vl->initial_state(batch);
          const auto carry = torch::randn({batch, 3, 64}) * 0.3;
          std::vector<Network> networks = {
              {"actor", actor->macs(shape), actor.ptr(),
               [&] {
                 const auto out = actor->evaluate(graph, actor_state, actions);
                 return out.log_prob.sum() + out.entropy.sum();
               }},
              {"Vl", vl->macs(shape), vl.ptr(),
               [&] { return vl->forward(graph, vl_state).value.sum(); }},
              {"Vh", vh->macs(shape), vh.ptr(),
               [&] { return vh->forward_with_carry(graph, carry).value.sum(); }},
          };
          if (!options->networks.empty()) {
            networks.erase(std::remove_if(networks.begin(), networks.end(),
                                          [&](const Network& net) {
                                            return std::find(options->networks.begin(),
                                                             options->networks.end(),
                                                             net.name) == options->networks.end();
                                          }),
                           networks.end());
          }
          // One untimed forward+backward per network first: the first pass touches fresh pages
          // for every intermediate tensor (DESIGN §11), which is not the steady state.
          for (const auto& net : networks) net.forward().backward();
          std::vector<bench::BenchCase> cases;
          for (const auto& net : networks) {
            if (options->profile_top > 0) {
              experiments::OpProfile profile;
              profile.start();
              for (int pass = 0; pass < kProfiledPasses; ++pass) {
                net.module->zero_grad();
                net.forward().backward();
              }
              profile.stop();
              profiles.push_back({{"network", net.name},
                                  {"batch", batch},
                                  {"passes", kProfiledPasses},
                                  {"op_profile", profile.table(options->profile_top)}});
            }
            for (const bool backward : {false, true}) {
              const std::string mode = backward ? "forward_backward" : "forward";
              cases.push_back({"models/" + net.name + "/" + mode + "/B=" + std::to_string(batch),
                               [&net, backward, batch](benchmark::State& state) {
                                 for (auto _ : state) {
                                   if (backward) {
                                     net.module->zero_grad();
                                     net.forward().backward();
                                   } else {
                                     torch::NoGradGuard no_grad;
                                     benchmark::DoNotOptimize(net.forward().item<float>());
                                   }
                                 }
                                 state.counters["graphs_per_s"] = benchmark::Counter(
                                     batch, benchmark::Counter::kIsIterationInvariantRate);
                               },
                               {{"network", net.name},
                                {"mode", mode},
                                {"batch", batch},
                                {"macs_per_graph", net.macs_per_graph},
                                {"flop_per_graph", 2 * net.macs_per_graph * (backward ? 3 : 1)}}});
            }
          }
          for (auto& row :
               bench::run_bench_cases(cases, bench::BenchOptions{options->min_time_s})) {
            row["gflops"] =
                row["graphs_per_s"].get<double>() * row["flop_per_graph"].get<double>() * 1e-9;
            rows.push_back(row);
          }
        }
        nlohmann::json matmul = nlohmann::json::object();
        for (int n : {256, 1024}) {
          matmul["n=" + std::to_string(n)] = bench::measure_matmul_gflops(n, 0.5);
        }
        std::cout << nlohmann::json{{"benchmark", "models"},
                                    {"graph", {{"V", 31}, {"N", 3}, {"K", 14}, {"F", 7}, {"E", 4}}},
                                    {"threads", torch::get_num_threads()},
                                    {"blas_kernels", core::blas_kernels()},
                                    {"matmul_gflops", matmul},
                                    {"results", rows},
                                    {"profiles", profiles}}
                         .dump(2)
                  << "\n";
        return 0;
      }};
}

}  // namespace smarl::cli
