// A static split of an index range over threads, for the evaluation's independent distance
// queries. Each index writes only its own slot, so the result is the same for any thread count
// (same seed, same bytes). std::thread rather than TBB or OpenMP: CGAL's parallel tag needs TBB,
// which the project does not otherwise use, and a split this plain needs neither.
#pragma once

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

#ifdef __linux__
#include <sched.h>
#endif

namespace surfmap::evaluation {

// The processors this process may run on: its CPU affinity where the system says (a container's
// cpuset), else std::thread::hardware_concurrency(), and at least 1.
inline unsigned availableProcessors() {
#ifdef __linux__
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return static_cast<unsigned>(n);
  }
#endif
  return std::max(1u, std::thread::hardware_concurrency());
}

// Items a thread must have to be worth starting: below a few thousand queries a thread costs
// more to start than it saves.
constexpr std::size_t kItemsPerThread = 4096;

// The threads parallelFor uses for `requested` (0: one per available processor) on `work` items.
inline unsigned threadCount(unsigned requested, std::size_t work) {
  const unsigned n = requested > 0 ? requested : availableProcessors();
  const std::size_t useful = std::max<std::size_t>(1, work / kItemsPerThread);
  return static_cast<unsigned>(std::min<std::size_t>(n, useful));
}

// Calls body(begin, end) on contiguous slices of [0, n), one slice per thread. A thread the
// system refuses to start (a process limit) has its slice run here instead, so the work is done
// and the figures are the same. An exception a slice throws is rethrown here once every thread
// has finished: that of the lowest slice that threw.
template <typename Body>
void parallelFor(std::size_t n, unsigned requested_threads, Body&& body) {
  const unsigned threads = threadCount(requested_threads, n);
  if (threads <= 1) {
    body(std::size_t{0}, n);
    return;
  }
  std::vector<std::exception_ptr> errors(threads);
  const auto slice = [&](unsigned t) {
    try {
      body(n * t / threads, n * (t + 1) / threads);
    } catch (...) {
      errors[t] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(threads);
  unsigned t = 1;  // slice 0 runs on this thread, after the others are started
  for (; t < threads; ++t) {
    try {
      pool.emplace_back(slice, t);
    } catch (...) {  // std::system_error (a process limit), std::bad_alloc
      break;
    }
  }
  for (unsigned rest = t; rest < threads; ++rest) slice(rest);
  slice(0);
  for (auto& th : pool) th.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace surfmap::evaluation
