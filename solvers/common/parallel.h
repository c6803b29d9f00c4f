#pragma once
// Fixed-block parallel loop shared by the solvers' kernels.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace blend::solvers {

/// Calls fn(b) for b in [0, num_blocks) on up to `threads` threads (the
/// caller's included), blocks handed out dynamically. fn must not throw and
/// must only write data owned by its block. Callers that reduce (sum) over
/// blocks store one partial result per block and add them in block order, so
/// the result does not depend on the thread count.
template <typename Fn>
void parallel_blocks(int threads, std::size_t num_blocks, const Fn& fn) {
  const auto t = static_cast<std::size_t>(std::max(1, threads));
  if (t <= 1 || num_blocks <= 1) {
    for (std::size_t b = 0; b < num_blocks; ++b) fn(b);
    return;
  }
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t b; (b = next.fetch_add(1, std::memory_order_relaxed)) < num_blocks;) fn(b);
  };
  std::vector<std::thread> pool;
  const std::size_t extra = std::min(t, num_blocks) - 1;
  pool.reserve(extra);
  for (std::size_t i = 0; i < extra; ++i) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
}

}  // namespace blend::solvers
