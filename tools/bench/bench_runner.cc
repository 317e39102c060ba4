#include "tools/bench/bench_runner.h"

#include <torch/torch.h>

#include "core/errors.h"

namespace smarl::bench {

namespace {
class CollectingReporter : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& run : runs) {
      if (run.error_occurred) {
        throw core::Error("benchmark " + run.benchmark_name() + " failed: " + run.error_message);
      }
      nlohmann::json row = nlohmann::json::object();
      row["name"] = run.benchmark_name();
      row["iterations"] = run.iterations;
      row["real_time_s"] =
          run.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(run.time_unit);
      for (const auto& [key, counter] : run.counters) row[key] = counter.value;
      rows.push_back(row);
    }
  }
  std::vector<nlohmann::json> rows;
};
}  // namespace

nlohmann::json run_bench_cases(const std::vector<BenchCase>& cases, const BenchOptions& options) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& bench_case : cases) {
    benchmark::ClearRegisteredBenchmarks();
    auto* registered = benchmark::RegisterBenchmark(bench_case.name.c_str(), bench_case.body);
    registered->UseRealTime()->Unit(benchmark::kMillisecond);
    if (options.iterations > 0) {
      registered->Iterations(options.iterations);
    } else if (options.min_time_s > 0.0) {
      registered->MinTime(options.min_time_s);
    } else {
      // --min-time 0 (the CLIs accept it): one iteration. Google Benchmark aborts the process on
      // a MinTime of 0.
      registered->Iterations(1);
    }
    CollectingReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    for (auto& row : reporter.rows) {
      for (const auto& item : bench_case.labels.items()) row[item.key()] = item.value();
      out.push_back(row);
    }
  }
  benchmark::ClearRegisteredBenchmarks();
  return out;
}

double measure_matmul_gflops(int n, double min_time_s) {
  torch::NoGradGuard no_grad;
  const auto a = torch::randn({n, n});
  const auto b = torch::randn({n, n});
  auto c = torch::mm(a, b);  // warm up
  std::vector<BenchCase> cases = {{"matmul/n=" + std::to_string(n), [&](benchmark::State& state) {
                                     for (auto _ : state) {
                                       c = torch::mm(a, b);
                                       benchmark::DoNotOptimize(c.data_ptr());
                                     }
                                     state.counters["gflops"] = benchmark::Counter(
                                         2.0 * n * n * n * 1e-9,
                                         benchmark::Counter::kIsIterationInvariantRate);
                                   }}};
  const auto rows = run_bench_cases(cases, BenchOptions{min_time_s});
  return rows.at(0).at("gflops").get<double>();
}

}  // namespace smarl::bench
