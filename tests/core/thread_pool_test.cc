#include "core/thread_pool.h"

#include <atomic>
#include <chrono>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace smarl::core {
namespace {

TEST(ThreadPool, BlocksPartitionTheRangeContiguously) {
  for (int workers : {1, 2, 3, 7}) {
    for (int64_t n : {0, 1, 5, 100}) {
      int64_t expected_begin = 0;
      for (int w = 0; w < workers; ++w) {
        const auto [begin, end] = ThreadPool::block(n, workers, w);
        EXPECT_EQ(begin, expected_begin);
        EXPECT_LE(end - begin, (n + workers - 1) / workers);
        expected_begin = end;
      }
      EXPECT_EQ(expected_begin, n);
    }
  }
  EXPECT_EQ(ThreadPool::block(10, 3, 0), (std::pair<int64_t, int64_t>{0, 3}));
  EXPECT_EQ(ThreadPool::block(10, 3, 1), (std::pair<int64_t, int64_t>{3, 6}));
  EXPECT_EQ(ThreadPool::block(10, 3, 2), (std::pair<int64_t, int64_t>{6, 10}));
}

TEST(ThreadPool, EveryItemRunsOnceOnItsWorker) {
  ThreadPool pool(3);
  for (int repeat = 0; repeat < 50; ++repeat) {
    std::vector<int> owner(101, -1);
    pool.parallel_for(101, [&](int64_t begin, int64_t end, int worker) {
      for (int64_t i = begin; i < end; ++i) owner[i] = worker;
    });
    for (int64_t i = 0; i < 101; ++i) {
      int expected = -1;
      for (int w = 0; w < 3; ++w) {
        const auto [b, e] = ThreadPool::block(101, 3, w);
        if (i >= b && i < e) expected = w;
      }
      ASSERT_EQ(owner[i], expected);
    }
  }
}

TEST(ThreadPool, ResultsAreIndependentOfThreadCount) {
  std::vector<double> reference;
  for (int threads : {1, 2, 4}) {
    ThreadPool pool(threads);
    std::vector<double> out(1000);
    pool.parallel_for(1000, [&](int64_t begin, int64_t end, int) {
      for (int64_t i = begin; i < end; ++i) out[i] = std::sin(0.1 * i) * std::exp(-0.001 * i);
    });
    if (reference.empty()) reference = out;
    EXPECT_EQ(out, reference);
  }
}

TEST(ThreadPool, RethrowsLowestWorkerErrorAfterAllBlocks) {
  ThreadPool pool(2);
  std::atomic<int> ran{0};
  try {
    pool.parallel_for(10, [&](int64_t begin, int64_t, int worker) {
      ++ran;
      throw std::runtime_error("worker " + std::to_string(worker));
    });
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "worker 0");
  }
  EXPECT_EQ(ran.load(), 2);
  // The pool keeps working after an error.
  int64_t total = 0;
  std::vector<int64_t> partial(2, 0);
  pool.parallel_for(10, [&](int64_t begin, int64_t end, int worker) {
    for (int64_t i = begin; i < end; ++i) partial[worker] += i;
  });
  total = partial[0] + partial[1];
  EXPECT_EQ(total, 45);
}

// Jobs that come while the workers still spin for the next one and jobs that come after they went
// to sleep (gaps of 0 and of several spin windows, in turn) each run every block exactly once,
// with each worker's own items, and a slow worker block is waited for past the caller's spin.
TEST(ThreadPool, JobsInsideAndAfterTheSpinWindowEachRunEveryItemOnce) {
  ThreadPool pool(3);
  const auto gap = std::chrono::duration<double>(4 * ThreadPool::kSpinSeconds);
  std::vector<int> counts(30);
  for (int round = 0; round < 12; ++round) {
    std::fill(counts.begin(), counts.end(), 0);
    pool.parallel_for(30, [&](int64_t begin, int64_t end, int worker) {
      EXPECT_EQ(ThreadPool::block(30, 3, worker), (std::pair<int64_t, int64_t>{begin, end}));
      if (round % 4 == 3 && worker == 2) std::this_thread::sleep_for(gap);  // caller sleeps too
      for (int64_t i = begin; i < end; ++i) ++counts[i];
    });
    for (int c : counts) ASSERT_EQ(c, 1) << "round " << round;
    if (round % 2 == 1) std::this_thread::sleep_for(gap);  // the workers go to sleep
  }
}

}  // namespace
}  // namespace smarl::core
