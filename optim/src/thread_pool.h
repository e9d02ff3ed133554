// A small fixed-size thread pool for independent tasks (the tuner's scenario simulations).
//
// ParallelFor(n, task) runs task(0) ... task(n - 1), each exactly once, on the pool's workers and
// the calling thread, and returns when all are done. Tasks write their results to their own
// slots; nothing here reorders or reduces, so the outcome does not depend on the thread count.
// An exception thrown by a task is rethrown by ParallelFor (the one of the lowest index).
// ParallelFor is not reentrant and is called from one thread at a time.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace bumpless::optim {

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

}  // namespace bumpless::optim
