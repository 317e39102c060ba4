#include "core/thread_pool.h"

#include <algorithm>
#include <chrono>

#include "core/cpu_set.h"

namespace smarl::core {

namespace {
// Spins until done() or kSpinSeconds have passed; whether done() became true.
template <class Done>
bool spin_until(const Done& done) {
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(ThreadPool::kSpinSeconds);
  while (true) {
    for (int i = 0; i < 64; ++i) {
      if (done()) return true;
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    }
    if (std::chrono::steady_clock::now() >= until) return done();
  }
}
}  // namespace

int usable_cores() {
  const auto cpus = affinity_cpus();
  if (!cpus.empty()) return static_cast<int>(cpus.size());
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

ThreadPool::ThreadPool(int num_threads)
    : num_threads_(num_threads > 0 ? num_threads : usable_cores()) {
  errors_.resize(num_threads_);
  for (int w = 1; w < num_threads_; ++w) threads_.emplace_back([this, w] { worker_loop(w); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (auto& t : threads_) t.join();
}

std::pair<int64_t, int64_t> ThreadPool::block(int64_t n, int workers, int w) {
  const int64_t begin = n * w / workers;
  const int64_t end = n * (w + 1) / workers;
  return {begin, end};
}

void ThreadPool::parallel_for(int64_t n, const BlockFn& fn) {
  if (n <= 0) return;
  if (num_threads_ == 1) {
    fn(0, n, 0);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = &fn;
    job_n_ = n;
    pending_.store(num_threads_ - 1);
    std::fill(errors_.begin(), errors_.end(), nullptr);
    generation_.fetch_add(1);
  }
  start_cv_.notify_all();
  const auto [begin, end] = block(n, num_threads_, 0);
  try {
    if (begin < end) fn(begin, end, 0);
  } catch (...) {
    errors_[0] = std::current_exception();
  }
  spin_until([this] { return pending_.load(std::memory_order_acquire) == 0; });
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [this] { return pending_.load() == 0; });
  job_ = nullptr;
  for (auto& error : errors_) {
    if (error) std::rethrow_exception(error);
  }
}

void ThreadPool::worker_loop(int worker) {
  uint64_t seen = 0;
  while (true) {
    const BlockFn* job;
    int64_t n;
    spin_until([&] { return generation_.load(std::memory_order_acquire) != seen; });
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return stop_ || generation_.load() != seen; });
      if (stop_) return;
      seen = generation_.load();
      job = job_;
      n = job_n_;
    }
    const auto [begin, end] = block(n, num_threads_, worker);
    try {
      if (begin < end) (*job)(begin, end, worker);
    } catch (...) {
      errors_[worker] = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (pending_.fetch_sub(1) == 1) done_cv_.notify_one();
    }
  }
}

}  // namespace smarl::core
