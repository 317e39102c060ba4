#include "core/distributed.h"

#include <torch/csrc/distributed/c10d/FileStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <algorithm>
#include <cstdlib>

#include "core/errors.h"
#include "core/timer.h"

namespace smarl::core {

namespace {

int parse_count(const char* name, const char* text, int minimum) {
  const std::string value = text;
  if (value.empty() || value.size() > 9 || value.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(value) < minimum) {
    throw ConfigError(name, "'" + value + "' is not a number >= " + std::to_string(minimum));
  }
  return std::stoi(value);
}

std::shared_ptr<::gloo::transport::Device> make_device() {
  if (const char* interface = std::getenv("GLOO_SOCKET_IFNAME"); interface && *interface) {
    return ::c10d::ProcessGroupGloo::createDeviceForInterface(interface);
  }
  return ::c10d::ProcessGroupGloo::createDefaultDevice();
}

}  // namespace

LaunchInfo read_launch_info(const std::function<const char*(const char*)>& getenv) {
  LaunchInfo info;
  const struct {
    const char* rank;
    const char* size;
    const char* source;
  } schemes[] = {{"RANK", "WORLD_SIZE", "torchrun"},
                 {"SLURM_PROCID", "SLURM_NTASKS", "slurm"},
                 {"OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE", "openmpi"}};
  for (const auto& scheme : schemes) {
    const char* rank = getenv(scheme.rank);
    const char* size = getenv(scheme.size);
    if (!rank && !size) continue;
    // Slurm names every job step's rank, also a batch script's single one: only a step of
    // several tasks (srun -n N) is a launch.
    if (std::string(scheme.source) == "slurm" &&
        (!size || parse_count(scheme.size, size, 1) == 1)) {
      continue;
    }
    if (!rank || !size) {
      throw ConfigError(rank ? scheme.size : scheme.rank,
                        std::string("not set, but ") + (rank ? scheme.rank : scheme.size) +
                            " is: set both or neither");
    }
    info.rank = parse_count(scheme.rank, rank, 0);
    info.world_size = parse_count(scheme.size, size, 1);
    info.source = scheme.source;
    if (info.rank >= info.world_size) {
      throw ConfigError(scheme.rank, std::to_string(info.rank) + " is not below " + scheme.size +
                                         " " + std::to_string(info.world_size));
    }
    break;
  }
  if (info.world_size == 1) return info;
  if (const char* timeout = getenv("SMARL_DIST_TIMEOUT_S")) {
    info.timeout_s = parse_count("SMARL_DIST_TIMEOUT_S", timeout, 1);
  }
  const char* addr = getenv("MASTER_ADDR");
  const char* port = getenv("MASTER_PORT");
  if (!addr || !*addr) {
    throw ConfigError("MASTER_ADDR", "not set: " + std::to_string(info.world_size) +
                                         " ranks need the address of rank 0's host");
  }
  if (!port) throw ConfigError("MASTER_PORT", "not set: the port rank 0 listens on");
  info.master_addr = addr;
  info.master_port = parse_count("MASTER_PORT", port, 1);
  if (info.master_port > 65535) throw ConfigError("MASTER_PORT", std::string(port) + " is not a port");
  return info;
}

const std::vector<std::string>& launch_variables() {
  static const std::vector<std::string> names = {
      "RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT", "SLURM_PROCID",
      "SLURM_NTASKS", "OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE", "SMARL_DIST_TIMEOUT_S"};
  return names;
}

struct Communicator::Group {
  c10::intrusive_ptr<::c10d::Store> store;
  c10::intrusive_ptr<::c10d::ProcessGroupGloo> process_group;
};

Communicator::Communicator(std::unique_ptr<Group> group, int rank, int world_size)
    : group_(std::move(group)), rank_(rank), world_size_(world_size) {}

Communicator::~Communicator() = default;

namespace {

c10::intrusive_ptr<::c10d::ProcessGroupGloo> join(const c10::intrusive_ptr<::c10d::Store>& store,
                                                  int rank, int world_size,
                                                  std::chrono::seconds timeout) {
  auto options = ::c10d::ProcessGroupGloo::Options::create(
      std::chrono::duration_cast<std::chrono::milliseconds>(timeout));
  options->devices.push_back(make_device());
  options->threads = 1;
  return c10::make_intrusive<::c10d::ProcessGroupGloo>(store, rank, world_size, options);
}

}  // namespace

std::shared_ptr<Communicator> Communicator::connect(const LaunchInfo& info,
                                                    std::chrono::seconds timeout) {
  auto group = std::make_unique<Group>();
  try {
    ::c10d::TCPStoreOptions options;
    options.port = static_cast<std::uint16_t>(info.master_port);
    options.isServer = info.rank == 0;
    options.numWorkers = static_cast<std::size_t>(info.world_size);
    options.waitWorkers = true;
    options.timeout = std::chrono::duration_cast<std::chrono::milliseconds>(timeout);
    group->store = c10::make_intrusive<::c10d::TCPStore>(info.master_addr, options);
    group->process_group = join(group->store, info.rank, info.world_size, timeout);
  } catch (const c10::Error& e) {
    throw Error("rank " + std::to_string(info.rank) + " of " + std::to_string(info.world_size) +
                " could not join the group at " + info.master_addr + ":" +
                std::to_string(info.master_port) + ": " + e.msg().substr(0, 300));
  }
  return std::shared_ptr<Communicator>(
      new Communicator(std::move(group), info.rank, info.world_size));
}

std::shared_ptr<Communicator> Communicator::connect_file(const std::string& path, int rank,
                                                         int world_size,
                                                         std::chrono::seconds timeout) {
  auto group = std::make_unique<Group>();
  try {
    group->store = c10::make_intrusive<::c10d::FileStore>(path, world_size);
    group->store->setTimeout(std::chrono::duration_cast<std::chrono::milliseconds>(timeout));
    group->process_group = join(group->store, rank, world_size, timeout);
  } catch (const c10::Error& e) {
    throw Error("rank " + std::to_string(rank) + " of " + std::to_string(world_size) +
                " could not join the group of " + path + ": " + e.msg().substr(0, 300));
  }
  return std::shared_ptr<Communicator>(new Communicator(std::move(group), rank, world_size));
}

void Communicator::wait(const c10::intrusive_ptr<::c10d::Work>& work, const char* what) const {
  try {
    work->wait();
  } catch (const c10::Error& e) {
    throw Error("rank " + std::to_string(rank_) + " of " + std::to_string(world_size_) + ": " +
                what + " failed (did another rank stop?): " + e.msg().substr(0, 300));
  }
}

namespace {

// Adds the seconds of its scope to a counter (also when a collective throws).
class AddSeconds {
 public:
  explicit AddSeconds(double& total) : total_(total) {}
  ~AddSeconds() { total_ += clock_.seconds(); }

 private:
  double& total_;
  Stopwatch clock_;
};

// Up to this many ranks an average is an all-gather and a sum on every rank; beyond, Gloo's ring
// all-reduce (whose traffic does not grow with the ranks). Between two local ranks (one 2-CPU VM,
// 20k-200k floats) the all-reduce took 1.8-3.2 ms per call, the all-gather 0.36-1.5 ms: one per
// optimiser step, 48 per DGPPO iteration of the quickstart recipe.
constexpr int kMaxGatherRanks = 16;

}  // namespace

void Communicator::average(const std::vector<torch::Tensor>& tensors) {
  if (world_size_ == 1 || tensors.empty()) return;
  const AddSeconds timed(seconds_in_collectives_);
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> flat;
  flat.reserve(tensors.size());
  const bool all_float32 = std::all_of(tensors.begin(), tensors.end(), [](const torch::Tensor& t) {
    return t.scalar_type() == torch::kFloat32;
  });
  const auto sum_type = all_float32 ? torch::kFloat32 : torch::kFloat64;
  for (const auto& t : tensors) flat.push_back(t.detach().reshape({-1}).to(sum_type));
  std::vector<torch::Tensor> buffer = {torch::cat(flat)};
  if (world_size_ <= kMaxGatherRanks) {
    // Every rank receives every rank's buffer and adds them in rank order: the same sums, bit for
    // bit, on every rank.
    std::vector<std::vector<torch::Tensor>> gathered(1);
    for (int r = 0; r < world_size_; ++r) gathered[0].push_back(torch::empty_like(buffer[0]));
    wait(group_->process_group->allgather(gathered, buffer), "all-gather");
    buffer[0].copy_(gathered[0][0]);
    for (int r = 1; r < world_size_; ++r) buffer[0].add_(gathered[0][r]);
  } else {
    wait(group_->process_group->allreduce(buffer), "all-reduce");
  }
  buffer[0].div_(static_cast<double>(world_size_));
  int64_t offset = 0;
  for (const auto& t : tensors) {
    const int64_t n = t.numel();
    t.copy_(buffer[0].narrow(0, offset, n).view(t.sizes()));
    offset += n;
  }
}

void Communicator::broadcast(const std::vector<torch::Tensor>& tensors, int root) {
  if (world_size_ == 1 || tensors.empty()) return;
  const AddSeconds timed(seconds_in_collectives_);
  torch::NoGradGuard no_grad;
  for (const auto& t : tensors) {
    std::vector<torch::Tensor> one = {t.detach().contiguous()};
    ::c10d::BroadcastOptions options;
    options.rootRank = root;
    wait(group_->process_group->broadcast(one, options), "broadcast");
    if (!one[0].is_same(t)) t.copy_(one[0]);
  }
}

void Communicator::barrier() {
  if (world_size_ == 1) return;
  const AddSeconds timed(seconds_in_collectives_);
  wait(group_->process_group->barrier(), "barrier");
}

}  // namespace smarl::core
