// Work spread over threads so that the result does not depend on their number (internal to the
// library): the search's starts and refinements, the silhouettes.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace visgrasp::internal {

/// Calls job(i) for i in [0, n), each job on its own: min(n, threads) workers, the calling
/// thread one of them, each taking the next job not yet taken (1 or fewer threads: all in the
/// calling thread, in order). Every job runs; afterwards the exception of the lowest i that threw
/// is rethrown, so that which error surfaces does not depend on the thread count either.
template <class Job>
void ParallelFor(size_t n, int threads, const Job& job) {
  std::vector<std::exception_ptr> errors(n);
  auto run = [&](size_t i) {
    try {
      job(i);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  };
  const size_t workers = std::min(n, static_cast<size_t>(std::max(threads, 1)));
  if (workers <= 1) {
    for (size_t i = 0; i < n; ++i) run(i);
  } else {
    std::atomic<size_t> next{0};
    auto work = [&] {
      for (size_t i = next++; i < n; i = next++) run(i);
    };
    std::vector<std::thread> pool;
    for (size_t w = 1; w < workers; ++w) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace visgrasp::internal
