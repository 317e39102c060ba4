// smarl bench eval RUN: the cost of `smarl eval` at scale — a run's policy evaluated on E episodes
// at N agents with its trained agent and obstacle density (as `smarl eval --agents N
// --keep-density`), for N in --agents (default 8, 512, 4096): wall seconds per agent-step (env
// step and policy together, the median of --repeats evaluations) and the process's peak resident
// memory after it. The N are run in increasing order in one process, so a peak is the largest of
// that N and every smaller one (memory grows with N). Nothing is written to the run folder.
#include <sys/resource.h>

#include <algorithm>
#include <iostream>
#include <memory>
#include <vector>

#include <torch/torch.h>

#include "core/timer.h"
#include "experiments/evaluate.h"
#include "experiments/evaluate_run.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {

struct EvalBenchOptions {
  std::string run;
  std::vector<int> agents = {8, 512, 4096};
  int episodes = 4;
  int repeats = 1;
};

double peak_resident_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // Linux: KiB
}

nlohmann::json run_eval_bench(EvalBenchOptions o, const Registries& registries) {
  std::sort(o.agents.begin(), o.agents.end());
  nlohmann::json rows = nlohmann::json::array();
  for (const int n : o.agents) {
    experiments::EvalRunOptions options;
    options.agents = n;
    options.keep_density = true;
    options.episodes = o.episodes;
    auto setup = experiments::prepare_evaluation(o.run, options, registries);
    const auto& spec = setup.env->spec();
    std::vector<double> seconds;
    experiments::EvalResult result;
    for (int r = 0; r < o.repeats; ++r) {
      const core::Stopwatch clock;
      result = experiments::evaluate_policy(*setup.algorithm, *setup.env, experiments::EvalOptions{});
      seconds.push_back(clock.seconds());
    }
    std::sort(seconds.begin(), seconds.end());
    const double median = seconds[seconds.size() / 2];
    const double agent_steps = static_cast<double>(o.episodes) * spec.max_steps * spec.num_agents;
    rows.push_back({{"N", spec.num_agents},
                    {"episodes", o.episodes},
                    {"steps", spec.max_steps},
                    {"env", setup.env_config},
                    {"seconds", median},
                    {"us_per_agent_step", median * 1e6 / agent_steps},
                    {"peak_rss_mib", peak_resident_mib()},
                    {"safe_rate", result.metrics.safe_rate},
                    {"reward", result.metrics.reward}});
    std::cerr << "bench eval: N=" << spec.num_agents << ": " << median << " s, "
              << median * 1e6 / agent_steps << " us per agent-step, peak " << peak_resident_mib()
              << " MiB\n";
  }
  return rows;
}

}  // namespace

Command add_bench_eval(CLI::App& bench) {
  auto options = std::make_shared<EvalBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "eval", "smarl eval at N agents (kept density): time per agent-step and peak memory");
  app->add_option("run", options->run, "Run folder whose latest intact checkpoint is evaluated")
      ->required();
  app->add_option("--agents", options->agents, "Agent counts N (repeatable; run in increasing order)")
      ->check(CLI::Range(1, 1 << 20));
  app->add_option("--episodes", options->episodes, "Episodes E per evaluation")
      ->check(CLI::Range(1, 1 << 16));
  app->add_option("--repeats", options->repeats, "Evaluations per N (the median is reported)")
      ->check(CLI::Range(1, 1000));
  return {app, [options](Registries& registries) {
            const auto rows = run_eval_bench(*options, registries);
            std::cout << nlohmann::json{{"benchmark", "eval"}, {"run", options->run},
                                        {"results", rows}}
                             .dump(2)
                      << "\n";
            return 0;
          }};
}

}  // namespace smarl::cli
