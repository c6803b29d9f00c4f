// Tests of the shared parallel loop (solvers/common/parallel.h): every block
// runs once, block-ordered reductions do not depend on the thread count, the
// pool serves several calling threads at once and nested loops, and a
// throwing block ends its loop with the exception rethrown to the caller.
#include "solvers/common/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <thread>
#include <vector>

namespace blend::solvers {
namespace {

TEST(Parallel, ResolveThreads) {
  EXPECT_EQ(resolve_threads(3), 3);
  EXPECT_EQ(resolve_threads(1), 1);
  const int automatic = resolve_threads(0);
  EXPECT_GE(automatic, 1);
  EXPECT_LE(automatic, 8);
}

TEST(Parallel, EveryBlockRunsOnce) {
  for (int threads : {1, 2, 3, 8}) {
    for (std::size_t blocks :
         {std::size_t{0}, std::size_t{1}, std::size_t{2}, std::size_t{7}, std::size_t{1000}}) {
      std::vector<std::atomic<int>> count(blocks);
      parallel_blocks(threads, blocks, [&](std::size_t b) { count[b].fetch_add(1); });
      for (std::size_t b = 0; b < blocks; ++b) EXPECT_EQ(count[b].load(), 1) << threads << " " << b;
    }
  }
}

TEST(Parallel, RangesCoverTheIndicesInContiguousPieces) {
  for (int threads : {1, 2, 5}) {
    for (std::ptrdiff_t n : {0, 1, 3, 10, 4097, 100000}) {
      for (std::ptrdiff_t grain : {1, 2, 4096}) {
        std::vector<int> hit(static_cast<std::size_t>(n), 0);
        std::atomic<int> ranges{0};
        parallel_ranges(threads, n, grain, [&](std::ptrdiff_t begin, std::ptrdiff_t end) {
          ranges.fetch_add(1);
          EXPECT_LE(begin, end);
          for (std::ptrdiff_t i = begin; i < end; ++i) ++hit[static_cast<std::size_t>(i)];
        });
        for (std::ptrdiff_t i = 0; i < n; ++i) ASSERT_EQ(hit[static_cast<std::size_t>(i)], 1);
        const std::ptrdiff_t most =
            std::max<std::ptrdiff_t>(1, std::min<std::ptrdiff_t>(threads, n / grain));
        EXPECT_EQ(ranges.load(), most) << threads << " " << n << " " << grain;
      }
    }
  }
}

/// Σ sin(i) over [0, n) by blocks of 97, partial sums added in block order.
double block_sum(int threads, std::size_t n) {
  constexpr std::size_t kBlock = 97;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<double> part(blocks, 0.0);
  parallel_blocks(threads, blocks, [&](std::size_t b) {
    double s = 0.0;
    for (std::size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i)
      s += std::sin(static_cast<double>(i));
    part[b] = s;
  });
  double total = 0.0;
  for (double p : part) total += p;
  return total;
}

TEST(Parallel, BlockOrderedSumsDoNotDependOnTheThreadCount) {
  const double one = block_sum(1, 100000);
  for (int threads : {2, 3, 4, 8}) EXPECT_EQ(block_sum(threads, 100000), one) << threads;
}

TEST(Parallel, SeveralCallersAndNestedLoops) {
  // Four threads run loops at once, each block of which runs a loop of its
  // own: every inner block runs once and every sum is the serial one.
  const double expected = block_sum(1, 5000);
  std::vector<std::thread> callers;
  std::vector<int> ok(4, 0);
  for (int c = 0; c < 4; ++c) {
    callers.emplace_back([&, c] {
      int good = 0;
      for (int round = 0; round < 20; ++round) {
        std::vector<double> sums(6, 0.0);
        parallel_blocks(3, sums.size(), [&](std::size_t b) { sums[b] = block_sum(2, 5000); });
        for (double s : sums) good += s == expected ? 1 : 0;
      }
      ok[static_cast<std::size_t>(c)] = good;
    });
  }
  for (std::thread& t : callers) t.join();
  for (int c = 0; c < 4; ++c) EXPECT_EQ(ok[static_cast<std::size_t>(c)], 20 * 6) << "caller " << c;
}

TEST(Parallel, AThrowingBlockEndsTheLoopAndRethrows) {
  for (int threads : {1, 2, 4}) {
    std::atomic<int> ran{0};
    EXPECT_THROW(parallel_blocks(threads, 10000,
                                 [&](std::size_t b) {
                                   ran.fetch_add(1);
                                   if (b == 3) throw std::runtime_error("block 3");
                                 }),
                 std::runtime_error)
        << threads;
    EXPECT_GE(ran.load(), 4);
    // The pool still works afterwards.
    EXPECT_EQ(block_sum(threads, 1000), block_sum(1, 1000));
  }
}

}  // namespace
}  // namespace blend::solvers
