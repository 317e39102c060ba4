#include "experiments/rank_sync.h"

#include <cmath>

#include "core/errors.h"
#include "core/fnv1a.h"

namespace smarl::experiments {

void check_ranks_in_sync(core::Communicator& ranks, const std::vector<torch::Tensor>& parameters) {
  std::vector<torch::Tensor> reference;
  for (const auto& p : parameters) reference.push_back(p.detach().clone());
  ranks.broadcast(reference, 0);
  for (size_t i = 0; i < parameters.size(); ++i) {
    if (!torch::equal(reference[i], parameters[i].detach())) {
      throw core::Error("rank " + std::to_string(ranks.rank()) + ": parameter tensor " +
                        std::to_string(i) +
                        " differs from rank 0's after training (did the ranks get the same "
                        "configuration and binary?)");
    }
  }
}

void stop_unless_ranks_agree(core::Communicator& ranks, uint64_t value, const std::string& what,
                             const std::string& hint) {
  auto reference = torch::tensor({static_cast<int64_t>(value)}, torch::kInt64);
  ranks.broadcast({reference}, 0);
  const bool same = reference.item<int64_t>() == static_cast<int64_t>(value);
  auto mismatches = torch::tensor({same ? 0.0 : 1.0}, torch::kFloat64);
  ranks.average({mismatches});
  if (!same) {
    throw core::Error("rank " + std::to_string(ranks.rank()) + ": its " + what +
                      " differs from rank 0's (" + hint + ")");
  }
  if (mismatches.item<double>() > 0) {
    throw core::Error("rank " + std::to_string(ranks.rank()) + ": " +
                      std::to_string(std::lround(mismatches.item<double>() * ranks.world_size())) +
                      " rank(s) started with another " + what + " than rank 0's; every rank stops");
  }
}

core::MetricsRow average_over_ranks(const core::MetricsRow& row, core::Communicator& ranks) {
  std::string keys;
  for (const auto& entry : row.items()) keys += entry.first + '\n';
  stop_unless_ranks_agree(ranks, core::fnv1a(keys), "set of logged update keys",
                          "every rank must run the same algorithm and binary");
  auto values = torch::empty({static_cast<int64_t>(row.items().size())}, torch::kFloat64);
  for (size_t i = 0; i < row.items().size(); ++i) values[i] = row.items()[i].second;
  ranks.average({values});
  core::MetricsRow out;
  for (size_t i = 0; i < row.items().size(); ++i) {
    const auto& [key, own] = row.items()[i];
    // Timings stay this process's own, like the trainer's time/collect and time/update, so that
    // the parts of an update add up to at most the whole.
    out.set(key, key.rfind("time/", 0) == 0 ? own : values[i].item<double>());
  }
  return out;
}

}  // namespace smarl::experiments
