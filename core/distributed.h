// Data-parallel training across processes (DESIGN §9): LibTorch's c10d process groups over Gloo.
// Every rank owns its envs and computes gradients on its own data; NetworkOptimizer averages them
// over the ranks before clipping, so every rank takes the same step and the networks stay equal.
//
// Launch (like torchrun): every process gets RANK, WORLD_SIZE, MASTER_ADDR and MASTER_PORT; Slurm
// (SLURM_PROCID, SLURM_NTASKS, only when SLURM_NTASKS > 1: a batch script's own step has
// SLURM_PROCID 0 and is one process) and Open MPI (OMPI_COMM_WORLD_RANK, OMPI_COMM_WORLD_SIZE) name
// the rank and size too, MASTER_ADDR/MASTER_PORT still come from the user. Rank 0 hosts the TCP store
// the others rendezvous at. GLOO_SOCKET_IFNAME picks the network interface (else the one this
// host's name resolves to).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

namespace c10d {
class Work;
}  // namespace c10d

namespace smarl::core {

struct LaunchInfo {
  int rank = 0;
  int world_size = 1;
  std::string master_addr;
  int master_port = 0;
  std::string source;  // which variables named the rank: "torchrun", "slurm", "openmpi" or ""
  // How long a rank waits for the others, at the start and at every collective (while rank 0
  // evaluates or writes a checkpoint): SMARL_DIST_TIMEOUT_S, default 30 minutes.
  int timeout_s = 1800;
};

// Reads the launch variables through `getenv` (std::getenv in the CLI). world_size 1 when none
// are set. ConfigError naming the variable when they are inconsistent (a rank outside the world,
// a world without MASTER_ADDR / MASTER_PORT, a value that is not a number).
LaunchInfo read_launch_info(const std::function<const char*(const char*)>& getenv);

// Every variable read_launch_info reads: what a process that starts independent runs (a sweep)
// removes from its children's environment, so that none of them joins a group by accident.
const std::vector<std::string>& launch_variables();

class Communicator {
 public:
  // Joins the group of `info` (rank 0 hosts the store): waits up to `timeout` for every rank.
  static std::shared_ptr<Communicator> connect(const LaunchInfo& info,
                                               std::chrono::seconds timeout);
  // Joins a group whose ranks meet through a file (one machine; for tests and local runs).
  static std::shared_ptr<Communicator> connect_file(const std::string& path, int rank,
                                                    int world_size, std::chrono::seconds timeout);
  ~Communicator();

  int rank() const { return rank_; }
  int world_size() const { return world_size_; }

  // In place: every tensor becomes its mean over the ranks, the same bits on every rank (up to 16
  // ranks one flat all-gather, then every rank adds the buffers in rank order; beyond, one ring
  // all-reduce, whose sums are each formed once and sent to all). Every rank must pass the same
  // shapes and dtypes. The sums are float32 when every tensor is float32 (half the bytes of
  // float64), float64 otherwise. With two ranks the float32 means are those of the float64 sums:
  // rounding a + b to float64 and then to float32 gives the float32 rounding of a + b (53 >= 2·24
  // + 2 bits), and halving is exact, short of subnormals and of sums beyond float32's range. With
  // more ranks they may differ from float64 sums in the last bits, the same on every rank. A
  // failed collective (a rank died, the timeout passed) is a core::Error naming this rank.
  void average(const std::vector<torch::Tensor>& tensors);
  // In place: every rank's tensors become rank `root`'s.
  void broadcast(const std::vector<torch::Tensor>& tensors, int root = 0);
  void barrier();

  // Wall seconds this rank has spent in average, broadcast and barrier since it joined: the
  // copies, the transfers and the wait for the slowest rank (what data-parallel training pays on
  // top of one process).
  double seconds_in_collectives() const { return seconds_in_collectives_; }

 private:
  struct Group;
  Communicator(std::unique_ptr<Group> group, int rank, int world_size);
  void wait(const c10::intrusive_ptr<::c10d::Work>& work, const char* what) const;
  std::unique_ptr<Group> group_;
  int rank_ = 0;
  int world_size_ = 1;
  double seconds_in_collectives_ = 0.0;
};

}  // namespace smarl::core
