// Runs Google Benchmark cases registered at run time and returns their figures as JSON, so that
// `smarl bench ...` prints machine-readable throughput. A case reports its throughput through
// state.counters (use benchmark::Counter::kIsRate for per-second figures).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

namespace smarl::bench {

struct BenchCase {
  std::string name;                                  // "env/LidarSpread/B=32/N=8/threads=2"
  std::function<void(benchmark::State&)> body;       // the timed loop
  nlohmann::json labels = nlohmann::json::object();  // parameters copied into the result row
};

struct BenchOptions {
  double min_time_s = 0.5;  // per case; 0: one iteration
  int64_t iterations = 0;   // > 0: exactly this many iterations per case, min_time_s ignored
};

// One JSON object per case: its labels, "real_time_s" per iteration, "iterations", and every
// counter of the case (rates already divided by time).
nlohmann::json run_bench_cases(const std::vector<BenchCase>& cases, const BenchOptions& options);

// Measured single-precision matrix-multiply throughput (GFLOP/s) of LibTorch for n x n matrices
// with the current intra-op thread count.
double measure_matmul_gflops(int n, double min_time_s);

}  // namespace smarl::bench
