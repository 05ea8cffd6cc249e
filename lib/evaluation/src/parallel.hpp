// Internal: a static split of an index range over threads, for the evaluation's independent
// distance queries. Each index writes only its own slot, so the result is the same for any
// thread count (same seed, same bytes). std::thread rather than TBB or OpenMP: CGAL's parallel
// tag needs TBB, which the project does not otherwise use, and a split this plain needs neither.
#pragma once

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace surfmap::evaluation::internal {

// The threads to use for `requested` (0: one per hardware thread), never more than `work`
// items justify.
inline unsigned threadCount(unsigned requested, std::size_t work) {
  unsigned n = requested > 0 ? requested : std::max(1u, std::thread::hardware_concurrency());
  // Below a few thousand queries a thread costs more to start than it saves.
  constexpr std::size_t kPerThread = 4096;
  const std::size_t useful = std::max<std::size_t>(1, work / kPerThread);
  return static_cast<unsigned>(std::min<std::size_t>(n, useful));
}

// Calls body(begin, end, worker) on contiguous slices of [0, n), worker in [0, threads). The
// first exception a slice throws is rethrown here, after every thread has finished.
template <typename Body>
void parallelFor(std::size_t n, unsigned requested_threads, Body&& body) {
  const unsigned threads = threadCount(requested_threads, n);
  if (threads <= 1) {
    body(std::size_t{0}, n, 0u);
    return;
  }
  std::vector<std::exception_ptr> errors(threads);
  std::vector<std::thread> pool;
  pool.reserve(threads);
  for (unsigned t = 0; t < threads; ++t) {
    const std::size_t begin = n * t / threads, end = n * (t + 1) / threads;
    pool.emplace_back([&, begin, end, t] {
      try {
        body(begin, end, t);
      } catch (...) {
        errors[t] = std::current_exception();
      }
    });
  }
  for (auto& th : pool) th.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace surfmap::evaluation::internal
