#include "experiments/local_ranks.h"

#include <netinet/in.h>
#include <pthread.h>
#include <sys/socket.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <map>

#include "core/cpu_set.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/stop_signals.h"
#include "experiments/child_process.h"

namespace smarl::experiments {

namespace {

// The ranks' pids, for the signal handler (which may only read them and call kill).
constexpr int kMaxRanks = 1024;
volatile sig_atomic_t g_num_ranks = 0;
pid_t g_rank_pids[kMaxRanks];

void forward_signal(int signal) {
  for (int r = 0; r < g_num_ranks; ++r) {
    if (g_rank_pids[r] > 0) ::kill(g_rank_pids[r], signal);
  }
}

// Installs forward_signal for SIGINT, SIGTERM and SIGHUP while alive, except for a signal this
// process ignores (under nohup, or a background job of a script): the ranks keep ignoring that
// one, as a plain `smarl train` would. Restores the old handlers.
class ForwardSignals {
 public:
  ForwardSignals() {
    struct sigaction action {};
    action.sa_handler = forward_signal;
    sigemptyset(&action.sa_mask);
    for (int i = 0; i < 3; ++i) {
      ::sigaction(kSignals[i], nullptr, &previous_[i]);
      installed_[i] = previous_[i].sa_handler != SIG_IGN;
      if (installed_[i]) ::sigaction(kSignals[i], &action, nullptr);
    }
  }
  ~ForwardSignals() {
    for (int i = 0; i < 3; ++i) {
      if (installed_[i]) ::sigaction(kSignals[i], &previous_[i], nullptr);
    }
    g_num_ranks = 0;
  }
  ForwardSignals(const ForwardSignals&) = delete;
  ForwardSignals& operator=(const ForwardSignals&) = delete;

 private:
  static constexpr int kSignals[3] = {SIGINT, SIGTERM, SIGHUP};
  struct sigaction previous_[3];
  bool installed_[3] = {false, false, false};
};

std::string join(const std::vector<int>& cpus) {
  std::string out;
  for (const int cpu : cpus) out += (out.empty() ? "" : ",") + std::to_string(cpu);
  return out;
}

}  // namespace

std::vector<std::vector<int>> share_cpus(const std::vector<int>& cpus, int num_ranks) {
  SMARL_CHECK(!cpus.empty() && num_ranks > 0, "share_cpus needs CPUs and ranks");
  std::vector<std::vector<int>> shares(num_ranks);
  const int n = static_cast<int>(cpus.size());
  if (num_ranks >= n) {
    for (int r = 0; r < num_ranks; ++r) shares[r] = {cpus[r % n]};
    return shares;
  }
  int next = 0;
  for (int r = 0; r < num_ranks; ++r) {
    const int count = n / num_ranks + (r < n % num_ranks ? 1 : 0);
    shares[r].assign(cpus.begin() + next, cpus.begin() + next + count);
    next += count;
  }
  return shares;
}

int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof(address);
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
    port = ntohs(address.sin_port);
  }
  ::close(fd);
  return port;
}

int run_local_ranks(const LocalRanksConfig& config, std::ostream& log) {
  if (config.num_ranks < 2) {
    throw core::Error("--nproc: " + std::to_string(config.num_ranks) +
                      ": needs at least 2 ranks (1 is a plain `smarl train`)");
  }
  if (config.num_ranks > kMaxRanks) {
    throw core::Error("--nproc: " + std::to_string(config.num_ranks) + ": at most " +
                      std::to_string(kMaxRanks) + " ranks on one machine");
  }
  const auto self = core::read_launch_info([](const char* name) { return std::getenv(name); });
  if (self.world_size > 1) {
    throw core::Error("--nproc: this process is already rank " + std::to_string(self.rank) +
                      " of " + std::to_string(self.world_size) + " (" + self.source +
                      " variables); start one process per rank, or --nproc without them");
  }
  SMARL_CHECK(!config.argv.empty(), "the ranks need a command");
  const int port = free_loopback_port();
  if (port == 0)
    throw core::IoError("--nproc: no free TCP port on 127.0.0.1 for the ranks to meet");
  std::vector<int> cpus = config.cpus.empty() ? core::affinity_cpus() : config.cpus;
  if (cpus.empty()) cpus.push_back(0);  // the kernel could not say: all ranks share CPU 0
  const auto shares = share_cpus(cpus, config.num_ranks);

  // Every launch variable is replaced, apart from the user's timeout, which the ranks keep.
  std::vector<std::pair<std::string, std::string>> common = {
      {"WORLD_SIZE", std::to_string(config.num_ranks)},
      {"MASTER_ADDR", "127.0.0.1"},
      {"MASTER_PORT", std::to_string(port)},
      {"GLOO_SOCKET_IFNAME", "lo"}};
  if (const char* timeout = std::getenv("SMARL_DIST_TIMEOUT_S")) {
    common.emplace_back("SMARL_DIST_TIMEOUT_S", timeout);
  }
  log << "smarl: starting " << config.num_ranks << " ranks of one run on 127.0.0.1:" << port
      << "\n";

  // A signal that arrives while the ranks start waits until every pid is known, then reaches all
  // (blocked before the handlers exist, so none is lost in between).
  sigset_t ending, caller_mask;
  sigemptyset(&ending);
  for (const int signal : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&ending, signal);
  ::pthread_sigmask(SIG_BLOCK, &ending, &caller_mask);
  ForwardSignals forward;
  std::map<pid_t, int> running;  // pid -> rank
  int first_failure = 0;
  auto stop_others = [&] {
    for (const auto& entry : running) ::kill(entry.first, SIGTERM);
  };
  for (int r = 0; r < config.num_ranks; ++r) {
    ChildSpec child;
    child.argv = config.argv;
    child.unset_env = core::launch_variables();
    child.env = common;
    child.env.emplace_back("RANK", std::to_string(r));
    child.env.emplace_back("LOCAL_RANK", std::to_string(r));
    // The BLAS keeps smarl's one thread, or the user's OPENBLAS_NUM_THREADS (core/blas_threads.h).
    child.env.emplace_back("OMP_NUM_THREADS", std::to_string(shares[r].size()));
    child.cpus = shares[r];
    child.end_with_parent =
        true;  // a launcher killed outright (OOM, SIGKILL) takes its ranks along
    pid_t pid = -1;
    try {
      pid = start_child(child);
    } catch (...) {
      stop_others();
      ::pthread_sigmask(SIG_SETMASK, &caller_mask, nullptr);
      while (!running.empty()) running.erase(wait_child(-1).pid);
      throw;
    }
    running.emplace(pid, r);
    g_rank_pids[r] = pid;
    g_num_ranks = r + 1;
    log << "smarl: rank " << r << ": pid " << pid << ", CPUs " << join(shares[r]) << "\n";
  }
  log << std::flush;
  ::pthread_sigmask(SIG_SETMASK, &caller_mask, nullptr);
  while (!running.empty()) {
    const ChildExit exit = wait_child(-1);
    const auto it = running.find(exit.pid);
    if (it == running.end()) continue;  // not a rank
    const int rank = it->second;
    running.erase(it);
    g_rank_pids[rank] = -1;
    if (exit.exit_code == core::kStoppedExitCode && first_failure == 0) {
      // Stopped by a signal with its checkpoint: the others stop after the same iteration.
      first_failure = exit.exit_code;
      log << "smarl: rank " << rank << " stopped with a checkpoint (exit " << exit.exit_code
          << ")\n"
          << std::flush;
    } else if (exit.exit_code != 0 && first_failure == 0) {
      first_failure = exit.exit_code;
      log << "smarl: rank " << rank << " ended (" << describe_exit(exit) << ")"
          << (running.empty() ? "" : "; stopping the other ranks") << "\n"
          << std::flush;
      stop_others();
    }
  }
  return first_failure;
}

}  // namespace smarl::experiments
