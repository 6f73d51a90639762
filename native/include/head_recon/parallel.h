#pragma once
// A minimal parallel loop over an index range for the batched queries and per-vertex
// stages. Work is split into contiguous chunks, one per hardware thread; exceptions thrown
// by the body are rethrown on the calling thread (the first one wins).

#include <algorithm>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace head_recon {

/// Number of worker threads used by parallel_for (hardware concurrency, at least 1).
inline unsigned worker_count() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1u : n;
}

/// Calls body(begin, end) on disjoint chunks covering [0, count). Runs inline when count
/// is below min_parallel.
template <typename Body>
void parallel_for(std::ptrdiff_t count, Body&& body, std::ptrdiff_t min_parallel = 2048) {
  if (count <= 0) return;
  const unsigned workers = worker_count();
  if (count < min_parallel || workers == 1) {
    body(std::ptrdiff_t{0}, count);
    return;
  }
  const std::ptrdiff_t chunks = std::min<std::ptrdiff_t>(count, workers * 4);
  const std::ptrdiff_t step = (count + chunks - 1) / chunks;
  std::exception_ptr error;
  std::mutex error_mutex;
  std::vector<std::thread> threads;
  std::mutex next_mutex;
  std::ptrdiff_t next = 0;
  auto worker = [&]() {
    for (;;) {
      std::ptrdiff_t begin;
      {
        std::lock_guard<std::mutex> lock(next_mutex);
        begin = next;
        next += step;
      }
      if (begin >= count) return;
      try {
        body(begin, std::min(count, begin + step));
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  for (unsigned t = 1; t < workers; ++t) threads.emplace_back(worker);
  worker();
  for (auto& thread : threads) thread.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace head_recon
