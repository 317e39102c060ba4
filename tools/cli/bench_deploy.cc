// smarl bench deploy RUN: the cost of the deployment API (experiments/deployed_policy.h) — one
// DeployedPolicy::act() for B scenes of N agents, as microseconds per agent-step and agent-actions
// per second, for N in --agents (default 1, 8, 512). The scenes are the run's env at N agents
// with its trained agent and obstacle density (as `smarl eval --agents N --keep-density`), taken
// after a few random steps so the neighbour slots are filled as in an episode; building the graph
// (the env step) is not timed: a robot gets its graph from its own sensors.
#include <iostream>
#include <memory>
#include <numeric>

#include <torch/torch.h>

#include "core/blas_threads.h"
#include "core/errors.h"
#include "experiments/deployed_policy.h"
#include "experiments/evaluate_run.h"
#include "tools/bench/bench_runner.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {

struct DeployBenchOptions {
  std::string run;
  std::vector<int> agents = {1, 8, 512};
  int scenes = 1;   // B
  int threads = 1;  // LibTorch intra-op threads
  double min_time_s = 0.5;
  int warmup_steps = 10;  // random env steps before the timed graph
};

nlohmann::json run_deploy_bench(const DeployBenchOptions& o, Registries& registries) {
  torch::set_num_threads(o.threads);
  core::limit_blas_threads(1);
  auto policy = experiments::DeployedPolicy::load(o.run);
  if (!policy.env_id()) {
    throw core::Error(o.run + ": bench deploy needs a run folder (its env builds the scenes)");
  }
  const auto& entry = registries.envs.get(*policy.env_id());
  nlohmann::json rows = nlohmann::json::array();
  for (const int n : o.agents) {
    experiments::EvalRunOptions scaling;
    scaling.agents = n;
    scaling.keep_density = true;
    const core::Json config = experiments::eval_env_config(policy.env_config(), scaling);
    nlohmann::json labels = {{"env", *policy.env_id()}, {"B", o.scenes}, {"N", n},
                             {"threads", o.threads}};
    std::unique_ptr<envs::VecEnv> env;
    try {
      entry.validate(config, "env");
      env = entry.make(config, envs::EnvBuildOptions{o.scenes, 1});
    } catch (const core::ConfigError& e) {
      labels["skipped"] = e.what();
      rows.push_back(labels);
      continue;
    }
    std::vector<uint64_t> seeds(o.scenes);
    std::iota(seeds.begin(), seeds.end(), 1);
    core::GraphBatch graph = env->reset(seeds);
    torch::manual_seed(0);
    for (int t = 0; t < o.warmup_steps; ++t) {
      graph = env->step(torch::rand({o.scenes, n, env->spec().action_dim}) * 2 - 1).graph;
    }
    policy.reset();
    std::vector<bench::BenchCase> cases = {
        {"deploy/" + *policy.env_id() + "/B=" + std::to_string(o.scenes) +
             "/N=" + std::to_string(n),
         [&](benchmark::State& state) {
           for (auto _ : state) {
             const torch::Tensor actions = policy.act(graph);
             benchmark::DoNotOptimize(actions.data_ptr());
           }
           state.counters["agent_actions_per_s"] = benchmark::Counter(
               static_cast<double>(o.scenes) * n, benchmark::Counter::kIsIterationInvariantRate);
         },
         labels}};
    nlohmann::json row = bench::run_bench_cases(cases, bench::BenchOptions{o.min_time_s}).at(0);
    row["us_per_agent_step"] =
        row["real_time_s"].get<double>() * 1e6 / (static_cast<double>(o.scenes) * n);
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

Command add_bench_deploy(CLI::App& bench) {
  auto options = std::make_shared<DeployBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "deploy", "Deployment API: DeployedPolicy::act() cost per agent-step at N agents");
  app->add_option("run", options->run, "Run folder whose latest intact checkpoint is timed")
      ->required();
  app->add_option("--agents", options->agents, "Agent counts N (repeatable)")
      ->check(CLI::Range(1, 1 << 20));
  app->add_option("--scenes", options->scenes, "Scenes B per act() call")
      ->check(CLI::Range(1, 1 << 16));
  app->add_option("--threads", options->threads, "LibTorch intra-op threads")
      ->check(CLI::Range(1, 1024));
  app->add_option("--min-time", options->min_time_s, "Seconds per case")
      ->check(CLI::Range(0.0, 3600.0));
  return {app, [options](Registries& registries) {
            const auto rows = run_deploy_bench(*options, registries);
            std::cout << nlohmann::json{{"benchmark", "deploy"}, {"run", options->run},
                                        {"results", rows}}
                             .dump(2)
                      << "\n";
            return 0;
          }};
}

}  // namespace smarl::cli
