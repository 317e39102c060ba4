// A fixed pool of worker threads with a deterministic static partition: parallel_for(n, fn) splits
// [0, n) into `num_threads` contiguous blocks, block w always covering the same items, so work that
// writes only its own items gives bitwise the same result for every thread count.
//
// Hand-off: a worker that finished a block spins for up to kSpinSeconds on the job counter before
// it sleeps on the condition variable, and the calling thread spins as long for the workers'
// blocks to finish before it sleeps. On a VM, waking a thread whose CPU has gone idle took
// 170-290 us per parallel_for (a contact env's step at B = 128 on two threads: 0.15 s of its
// 1.47 s); a step that follows the last within the window now costs no wake-up.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace smarl::core {

// The CPUs this process may run on: its affinity mask (what `taskset`, a container's cpuset or a
// Slurm allocation grants), at least 1. Falls back to the hardware's count if the mask is unknown.
int usable_cores();

class ThreadPool {
 public:
  // fn(begin, end, worker) handles items [begin, end) on worker `worker` in [0, num_threads).
  using BlockFn = std::function<void(int64_t begin, int64_t end, int worker)>;

  // num_threads <= 0 means one per usable core (usable_cores()). The calling thread acts as worker 0.
  explicit ThreadPool(int num_threads = 1);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int num_threads() const { return num_threads_; }

  // Runs fn over [0, n) and waits for every block. If blocks throw, the exception of the lowest
  // worker index is rethrown (after all blocks finished).
  void parallel_for(int64_t n, const BlockFn& fn);

  // The block [begin, end) of worker w when n items are split over `workers`.
  static std::pair<int64_t, int64_t> block(int64_t n, int workers, int w);

  // How long a thread spins for the next job, or for the other blocks, before it sleeps.
  static constexpr double kSpinSeconds = 200e-6;

 private:
  void worker_loop(int worker);

  int num_threads_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  const BlockFn* job_ = nullptr;
  int64_t job_n_ = 0;
  // Written under mutex_; also read without it while spinning.
  std::atomic<uint64_t> generation_{0};
  std::atomic<int> pending_{0};
  bool stop_ = false;
  std::vector<std::exception_ptr> errors_;
};

}  // namespace smarl::core
