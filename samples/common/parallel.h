// Work sharing for the sample renderers: image rows (or chunks of shading points) handed out
// dynamically to a few threads, with the CPU time the workers spent. On a shared machine the
// CPU time does not count the time other processes held the cores, so it is the steadier
// measure of the work than wall time.
#pragma once

#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace pcso::samples {

// `threads` > 0, else all hardware threads.
inline unsigned worker_count(int threads) {
  if (threads > 0) return static_cast<unsigned>(threads);
  return std::max(1u, std::thread::hardware_concurrency());
}

inline double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Runs fn(begin, end, worker) over [0, count) in chunks of `chunk`, handed out dynamically to
// worker_count(threads) workers (rows cost differently: shadows fall on a few of them). Returns
// the CPU time the workers spent, summed. `worker` is in [0, worker_count(threads)).
template <typename Fn>
double parallel_chunks(size_t count, size_t chunk, int threads, Fn fn) {
  const size_t chunks = (count + chunk - 1) / chunk;
  const unsigned n = static_cast<unsigned>(std::min<size_t>(worker_count(threads), chunks));
  std::atomic<size_t> next{0};
  std::vector<double> cpu(std::max(1u, n), 0.0);
  auto work = [&](unsigned worker) {
    const double start = thread_cpu_seconds();
    for (;;) {
      const size_t c = next.fetch_add(1, std::memory_order_relaxed);
      if (c >= chunks) break;
      fn(c * chunk, std::min(count, (c + 1) * chunk), worker);
    }
    cpu[worker] = thread_cpu_seconds() - start;
  };
  if (n <= 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    pool.reserve(n);
    for (unsigned w = 0; w < n; ++w) pool.emplace_back(work, w);
    for (std::thread& t : pool) t.join();
  }
  double total = 0;
  for (double c : cpu) total += c;
  return total;
}

}  // namespace pcso::samples
