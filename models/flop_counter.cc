#include "models/flop_counter.h"

#include <atomic>

#include <torch/torch.h>

namespace smarl::models {

namespace {
std::atomic<int64_t> counted_macs{0};
}

void count_network_pass(int64_t graphs, int64_t macs_per_graph) {
  const int64_t passes = torch::GradMode::is_enabled() ? 3 : 1;
  counted_macs.fetch_add(passes * graphs * macs_per_graph, std::memory_order_relaxed);
}

double counted_flop() { return 2.0 * static_cast<double>(counted_macs.load()); }

}  // namespace smarl::models
