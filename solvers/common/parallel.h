#pragma once
// The project's parallel loop and thread count.
//
// One process-wide pool of persistent worker threads serves every parallel
// loop (the solver kernels, the ARAP passes, the multigrid cycles, the
// hierarchy's projection, the lattice skinning). A loop is a fixed set of
// blocks: the caller decides the blocks, the pool only decides which thread
// runs which block, so a loop whose blocks write disjoint data — and whose
// reductions keep one partial result per block, added in block order —
// gives bit-identical results for any thread count.
//
// Workers are started on first use, as many as the largest thread count
// requested so far minus one (the caller always works on its own loop), and
// live until the process exits. The pool is safe to call from several
// threads at once (concurrent loops share the workers; each caller runs the
// blocks nobody else has taken, so a loop never waits for a busy pool) and
// re-entrant (a block may run a parallel loop of its own). A block that
// throws ends its loop: blocks not yet started are skipped, and the first
// exception is rethrown to the caller once the running blocks have finished.
#include <algorithm>
#include <cstddef>

namespace blend::solvers {

/// The thread count for a request: `requested` when > 0, otherwise the
/// hardware concurrency, capped at 8 (1 when unknown). Options documented
/// as "0: hardware concurrency" resolve through this.
int resolve_threads(int requested);

namespace detail {
/// Runs task(context, b) for every b in [0, num_blocks) on the calling
/// thread and up to threads − 1 pool workers; returns when all have run.
void run_blocks(int threads, std::size_t num_blocks, void (*task)(const void*, std::size_t),
                const void* context);
}  // namespace detail

/// Calls fn(b) for b in [0, num_blocks) on up to `threads` threads (the
/// caller's included), blocks handed out dynamically. fn must only write
/// data owned by its block (a throwing block ends the loop, see above).
/// Callers that reduce (sum) over blocks store one partial result per block
/// and add them in block order, so the result does not depend on the thread
/// count.
template <typename Fn>
void parallel_blocks(int threads, std::size_t num_blocks, const Fn& fn) {
  if (threads <= 1 || num_blocks <= 1) {
    for (std::size_t b = 0; b < num_blocks; ++b) fn(b);
    return;
  }
  detail::run_blocks(
      threads, num_blocks,
      [](const void* f, std::size_t b) { (*static_cast<const Fn*>(f))(b); }, &fn);
}

/// Calls fn(begin, end) on contiguous ranges covering [0, n): r =
/// max(1, min(threads, n / grain)) ranges, range t = [n·t/r, n·(t+1)/r), so
/// every range but a lone one has at least `grain` (>= 1) indices. A
/// parallel_blocks over those ranges: fn must only write data owned by its
/// range; a kernel that computes every index independently gives the same
/// result for any thread count.
template <typename Fn>
void parallel_ranges(int threads, std::ptrdiff_t n, std::ptrdiff_t grain, const Fn& fn) {
  const std::ptrdiff_t r = std::max<std::ptrdiff_t>(
      1, std::min<std::ptrdiff_t>(threads, n / std::max<std::ptrdiff_t>(1, grain)));
  if (r == 1) {
    fn(std::ptrdiff_t{0}, n);
    return;
  }
  parallel_blocks(static_cast<int>(r), static_cast<std::size_t>(r), [&](std::size_t t) {
    const auto i = static_cast<std::ptrdiff_t>(t);
    fn(n * i / r, n * (i + 1) / r);
  });
}

}  // namespace blend::solvers
