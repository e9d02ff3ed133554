// Runs independent jobs on a few threads (the module's only parallel loop).
#pragma once

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace bumpless::commissioning::detail {

/// Runs `job(i)` for every i < count on up to `threads` threads; each result in its own slot,
/// so the results do not depend on the thread count. The first job's exception (in index
/// order) is rethrown once every job has run.
template <typename Result, typename Job>
std::vector<Result> RunParallel(std::size_t count, int threads, const Job& job) {
  std::vector<Result> results(count);
  const std::size_t workers =
      std::max<std::size_t>(1, std::min<std::size_t>(count, static_cast<std::size_t>(threads)));
  std::vector<std::exception_ptr> errors(count);
  {
    std::vector<std::jthread> pool;
    for (std::size_t w = 0; w < workers; ++w) {
      pool.emplace_back([&, w] {
        for (std::size_t i = w; i < count; i += workers) {
          try {
            results[i] = job(i);
          } catch (...) {
            errors[i] = std::current_exception();
          }
        }
      });
    }
  }
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return results;
}

}  // namespace bumpless::commissioning::detail
