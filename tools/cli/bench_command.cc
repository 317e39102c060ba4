// smarl bench <what>: throughput figures as JSON on stdout (Google Benchmark underneath). Each
// benchmark family adds one subcommand here.
#include <iostream>
#include <memory>

#include <torch/torch.h>

#include "core/blas_kernels.h"
#include "core/blas_threads.h"
#include "tools/bench/bench_runner.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct MatmulOptions {
  std::vector<int> sizes = {256, 512, 1024};
  std::vector<int> threads = {1, 2};
  double min_time_s = 0.5;
};

Command add_bench_matmul(CLI::App& bench) {
  auto options = std::make_shared<MatmulOptions>();
  CLI::App* app =
      bench.add_subcommand("matmul", "LibTorch float32 matrix-multiply GFLOP/s (roofline)");
  app->add_option("--sizes", options->sizes, "Matrix sizes n (n x n times n x n)")
      ->check(CLI::Range(1, 16384));
  app->add_option("--threads", options->threads, "Intra-op thread counts")
      ->check(CLI::Range(1, 1024));
  app->add_option("--min-time", options->min_time_s, "Seconds per case")
      ->check(CLI::Range(0.0, 3600.0));
  return {app, [options](Registries&) {
            nlohmann::json rows = nlohmann::json::array();
            for (int threads : options->threads) {
              // LibTorch's CPU products run on the BLAS's own threads, which torch's intra-op
              // count does not limit: without this a "1-thread" row ran OpenBLAS on every core.
              // An OPENBLAS_NUM_THREADS in the environment wins (blas_threads says what ran).
              torch::set_num_threads(threads);
              core::limit_blas_threads(threads);
              for (int n : options->sizes) {
                rows.push_back({{"n", n},
                                {"threads", threads},
                                {"blas_threads", core::blas_threads()},
                                {"gflops", bench::measure_matmul_gflops(n, options->min_time_s)}});
              }
            }
            std::cout << nlohmann::json{{"benchmark", "matmul"},
                                        {"blas_kernels", core::blas_kernels()},
                                        {"results", rows}}
                             .dump(2)
                      << "\n";
            return 0;
          }};
}
}  // namespace

Command add_bench_command(CLI::App& root, const std::vector<std::string>* plugins) {
  CLI::App* app = root.add_subcommand("bench", "Throughput benchmarks, printed as JSON");
  app->require_subcommand(1);
  auto subcommands = std::make_shared<std::vector<Command>>(std::vector<Command>{
      add_bench_matmul(*app),
      add_bench_env(*app),
      add_bench_bullet(*app),
      add_bench_models(*app),
      add_bench_deploy(*app),
      add_bench_eval(*app),
      add_bench_train(*app, plugins),
  });
  return {app, [subcommands](Registries& registries) {
            for (auto& command : *subcommands) {
              if (command.app->parsed()) return command.run(registries);
            }
            return 2;
          }};
}

}  // namespace smarl::cli
