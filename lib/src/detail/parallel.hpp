#pragma once
// A plain fork-join over index ranges for the per-point passes of large problems. Small
// ranges run on the caller's thread; nothing outlives the call (no hidden worker threads).

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace imucal::detail {

/// Calls fn(part, lo, hi) on `threads` disjoint ranges covering [0, n).
template <class Fn>
void parallel_chunks(std::size_t n, unsigned threads, Fn&& fn) {
  if (threads <= 1 || n < 20000) {
    fn(0u, std::size_t{0}, n);
    return;
  }
  std::vector<std::thread> pool;
  const std::size_t per = (n + threads - 1) / threads;
  for (unsigned t = 1; t < threads; ++t) {
    const std::size_t lo = t * per, hi = std::min(n, lo + per);
    if (lo >= hi) break;
    pool.emplace_back([&fn, t, lo, hi] { fn(t, lo, hi); });
  }
  fn(0u, std::size_t{0}, std::min(n, per));
  for (auto& th : pool) th.join();
}

/// Calls fn(k) for every k in [0, n) on up to `threads` threads (tasks of similar cost).
template <class Fn>
void parallel_tasks(std::size_t n, unsigned threads, Fn&& fn) {
  const std::size_t workers = std::min<std::size_t>(std::max(1u, threads), n);
  if (workers <= 1) {
    for (std::size_t k = 0; k < n; ++k) fn(k);
    return;
  }
  std::vector<std::thread> pool;
  for (std::size_t w = 1; w < workers; ++w)
    pool.emplace_back([&fn, w, n, workers] {
      for (std::size_t k = w; k < n; k += workers) fn(k);
    });
  for (std::size_t k = 0; k < n; k += workers) fn(k);
  for (auto& th : pool) th.join();
}

}  // namespace imucal::detail
