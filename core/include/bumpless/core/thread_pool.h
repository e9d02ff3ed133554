// The toolkit's one thread pool for independent tasks: the tuner's scenario simulations, the
// policy comparison (policy_comparison.h), the commissioning's simulation checks.
//
// ParallelFor(n, task) runs task(0) ... task(n - 1), each exactly once, on the pool's workers and
// the calling thread, and returns when all are done. Tasks write their results to their own
// slots; nothing here reorders or reduces, so the outcome does not depend on the thread count
// (callers reduce in index order). An exception thrown by a task is rethrown by ParallelFor once
// every task has run (the one of the lowest index). ParallelFor is not reentrant and is called
// from one thread at a time. Standard library threads only (core depends on Eigen alone).
#pragma once

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace bumpless {

/// Threads per core allowed where a thread count is an option (more only add switching
/// overhead: the simulations are CPU-bound).
inline constexpr int kMaxThreadsPerCore = 4;

/// kMaxThreadsPerCore x std::thread::hardware_concurrency() (x 1 when it is unknown).
int MaxThreads();

class ThreadPool {
 public:
  /// `threads` >= 1 threads in all (threads - 1 workers plus the caller); 0 means
  /// std::thread::hardware_concurrency().
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  void ParallelFor(std::size_t n, const std::function<void(std::size_t)>& task);
  int threads() const { return static_cast<int>(workers_.size()) + 1; }

 private:
  void RunTasks();
  void WorkerLoop();

  std::mutex mutex_;
  std::condition_variable start_;
  std::condition_variable done_;
  const std::function<void(std::size_t)>* task_ = nullptr;
  std::size_t count_ = 0;
  std::atomic<std::size_t> next_{0};
  std::vector<std::exception_ptr> errors_;
  std::uint64_t generation_ = 0;
  std::size_t busy_ = 0;
  bool stopping_ = false;
  std::vector<std::jthread> workers_;  // last: joined before the members above are destroyed
};

/// job(i) for every i < count on up to `threads` threads (0: all cores; never more threads than
/// jobs), on a pool made for the call. Result i in slot i, so the results do not depend on the
/// thread count; the exception of the lowest index is rethrown once every job has run.
/// Result must be default-constructible and move-assignable.
template <typename Result, typename Job>
std::vector<Result> ParallelMap(std::size_t count, int threads, const Job& job) {
  std::vector<Result> results(count);
  if (count == 0) return results;
  int n = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  n = static_cast<int>(std::clamp<std::size_t>(static_cast<std::size_t>(std::max(n, 1)), 1, count));
  ThreadPool pool(n);
  pool.ParallelFor(count, [&](std::size_t i) { results[i] = job(i); });
  return results;
}

}  // namespace bumpless
