// The one thread pool (core/thread_pool.h): every task once, results in index order whatever the
// thread count, the lowest-index exception rethrown after every task ran, a pool reused.
#include "bumpless/core/thread_pool.h"

#include <atomic>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace bumpless {
namespace {

// A task whose cost varies with i, so threads finish out of order.
double Work(std::size_t i) {
  double x = static_cast<double>(i);
  for (std::size_t k = 0; k < 2000 * (i % 7 + 1); ++k) x = std::sin(x) + static_cast<double>(i);
  return x;
}

TEST(ThreadPoolTest, EveryTaskOnceAndTheSameResultsForAnyThreadCount) {
  constexpr std::size_t kTasks = 97;
  const std::vector<double> serial = ParallelMap<double>(kTasks, 1, Work);
  ASSERT_EQ(serial.size(), kTasks);
  for (std::size_t i = 0; i < kTasks; ++i) EXPECT_EQ(serial[i], Work(i)) << i;
  for (int threads : {0, 2, 3, 8}) {
    EXPECT_EQ(ParallelMap<double>(kTasks, threads, Work), serial) << threads << " threads";
    ThreadPool pool(threads);
    EXPECT_GE(pool.threads(), 1);
    std::vector<std::atomic<int>> runs(kTasks);
    for (int round = 0; round < 3; ++round) {  // the same pool, several loops
      pool.ParallelFor(kTasks, [&](std::size_t i) { runs[i].fetch_add(1); });
    }
    for (std::size_t i = 0; i < kTasks; ++i) EXPECT_EQ(runs[i].load(), 3) << i;
  }
  EXPECT_TRUE(ParallelMap<double>(0, 4, Work).empty());
  EXPECT_EQ(ThreadPool(3).threads(), 3);
}

TEST(ThreadPoolTest, TheLowestIndexExceptionIsRethrownAfterEveryTaskRan) {
  for (int threads : {1, 2, 4}) {
    std::vector<std::atomic<int>> runs(20);
    try {
      ParallelMap<int>(20, threads, [&](std::size_t i) -> int {
        runs[i].fetch_add(1);
        if (i == 5 || i == 13) throw std::runtime_error("task " + std::to_string(i));
        return static_cast<int>(i);
      });
      ADD_FAILURE() << "no exception with " << threads << " threads";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), "task 5") << threads << " threads";
    }
    for (std::size_t i = 0; i < runs.size(); ++i) EXPECT_EQ(runs[i].load(), 1) << i;
  }
}

TEST(ThreadPoolTest, MaxThreadsIsAFewPerCore) {
  EXPECT_GE(MaxThreads(), kMaxThreadsPerCore);
  EXPECT_EQ(MaxThreads() % kMaxThreadsPerCore, 0);
}

}  // namespace
}  // namespace bumpless
