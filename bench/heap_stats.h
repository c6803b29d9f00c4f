#pragma once
// Heap accounting for one benchmark binary: malloc / calloc / realloc /
// free / memalign are interposed (operator new goes through malloc in
// libstdc++) and three process-wide counters are kept:
//   allocated  bytes ever allocated (usable sizes; a realloc counts its new block)
//   live       bytes currently allocated
//   peak       the largest `live` since the last reset_peak()
// Include this header in exactly ONE translation unit of a binary (each
// bench/*_bench.cpp is its own binary): it defines the C allocation
// functions. The counters are relaxed atomics: about 10 ns per call.
//
// StageMeter turns them into per-stage numbers:
//   StageMeter m;
//   for (auto _ : state) { m.start(); run_stage(); m.stop(); }
//   m.report(state);   // counters alloc_MiB, heap_peak_MiB, rss_peak_MiB
// alloc_MiB: mean bytes allocated per run of the stage; heap_peak_MiB: the
// largest rise of live heap above its level at start(), i.e. the stage's
// own working set (independent of glibc's trimming, unlike RSS);
// rss_peak_MiB: getrusage's ru_maxrss, the PROCESS high-water mark so far
// (it includes every earlier benchmark of the binary and the cached inputs,
// so it only ever grows; compare it between runs, not between stages).
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstddef>

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void __libc_free(void*);
void* __libc_memalign(size_t, size_t);
}

namespace blend::bench::heap {

inline std::atomic<long long> g_allocated{0}, g_live{0}, g_peak{0};

inline void note_alloc(void* p) {
  if (!p) return;
  const auto n = static_cast<long long>(malloc_usable_size(p));
  g_allocated.fetch_add(n, std::memory_order_relaxed);
  const long long now = g_live.fetch_add(n, std::memory_order_relaxed) + n;
  long long peak = g_peak.load(std::memory_order_relaxed);
  while (now > peak && !g_peak.compare_exchange_weak(peak, now, std::memory_order_relaxed)) {
  }
}
inline void note_free(void* p) {
  if (p) g_live.fetch_sub(static_cast<long long>(malloc_usable_size(p)), std::memory_order_relaxed);
}

inline long long allocated() { return g_allocated.load(std::memory_order_relaxed); }
inline long long live() { return g_live.load(std::memory_order_relaxed); }
inline long long peak() { return g_peak.load(std::memory_order_relaxed); }
inline void reset_peak() { g_peak.store(live(), std::memory_order_relaxed); }

/// Process high-water resident set size (ru_maxrss), MiB.
inline double rss_peak_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

constexpr double kMiB = 1024.0 * 1024.0;

/// Per-stage heap numbers (see the header comment).
class StageMeter {
 public:
  void start() {
    reset_peak();
    live0_ = live();
    alloc0_ = allocated();
  }
  void stop() {
    alloc_ += static_cast<double>(allocated() - alloc0_);
    peak_ = std::max(peak_, static_cast<double>(peak() - live0_));
    ++runs_;
  }
  void report(benchmark::State& state) const {
    state.counters["alloc_MiB"] = runs_ ? alloc_ / runs_ / kMiB : 0.0;
    state.counters["heap_peak_MiB"] = peak_ / kMiB;
    state.counters["rss_peak_MiB"] = rss_peak_mib();
  }

 private:
  long long live0_ = 0, alloc0_ = 0;
  double alloc_ = 0.0, peak_ = 0.0;
  int runs_ = 0;
};

}  // namespace blend::bench::heap

extern "C" {
void* malloc(size_t n) {
  void* p = __libc_malloc(n);
  blend::bench::heap::note_alloc(p);
  return p;
}
void* calloc(size_t a, size_t b) {
  void* p = __libc_calloc(a, b);
  blend::bench::heap::note_alloc(p);
  return p;
}
void* realloc(void* q, size_t n) {
  blend::bench::heap::note_free(q);
  void* p = __libc_realloc(q, n);
  if (p) {
    blend::bench::heap::note_alloc(p);
  } else if (q && n != 0) {
    // Failed: q is still live (not counted as a new allocation).
    blend::bench::heap::g_live.fetch_add(static_cast<long long>(malloc_usable_size(q)));
  }
  return p;
}
void free(void* p) {
  blend::bench::heap::note_free(p);
  __libc_free(p);
}
void* memalign(size_t a, size_t n) {
  void* p = __libc_memalign(a, n);
  blend::bench::heap::note_alloc(p);
  return p;
}
void* aligned_alloc(size_t a, size_t n) { return memalign(a, n); }
int posix_memalign(void** out, size_t a, size_t n) {
  void* p = memalign(a, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}
