// Merging the blended patch into the base (stage 9): stitch
// (libblend/merge/stitch.h) and morph (libblend/merge/morph.h), for generated
// flat bump patches of about 10k and 100k vertices (1M with
// BLEND_BENCH_LARGE=1) transferred onto generated open cylinders (radius 1,
// height 3) of about the same vertex count. The patch (side 1, tangent to
// the cylinder) covers ~5% of the cylinder, so the base is ~4.5× coarser
// than the patch under the footprint.
//
// Generation and the transfer itself are done once per size, outside the
// timing loop (cached per process); only the merge is timed.
//
//   BM_Stitch/<patch resolution>        stitch(base, transfer) with band 0 (the
//                                       fit's region hugs the patch, so the
//                                       default band reaches its boundary)
//   BM_Morph/<patch resolution>         morph(base, transfer), no refinement
//   BM_MorphRefined/<patch resolution>  morph with refine_edge = the patch's
//                                       mean edge length (refine_edge_for)
//
// Counters: vertex counts of patch, base and result, moved / added vertices
// (morph), removed base faces and gap triangles (stitch), and morph's split
// into refine and morph seconds.
// Run with the heap controlled (DESIGN.md §5), e.g. (one line)
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295
//   OPENBLAS_NUM_THREADS=1 build/bench/merge_bench
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "libblend/merge/morph.h"
#include "libblend/merge/stitch.h"
#include "libblend/synth/synth.h"
#include "libblend/pipeline/transfer.h"

namespace {

using namespace blend;

struct Inputs {
  Mesh base;
  TransferResult transfer;
};

const Inputs& inputs(int resolution) {
  static std::map<int, Inputs> cache;
  auto it = cache.find(resolution);
  if (it != cache.end()) return it->second;
  Inputs in;
  // Base of about resolution² vertices, n_around ≈ 2·n_along (cells of
  // similar sides: 2π/n_around vs 3/n_along).
  const int n_along = std::max(8, static_cast<int>(std::lround(resolution / std::sqrt(2.0))));
  const int n_around = std::max(8, resolution * resolution / n_along);
  in.base = synth::cylinder({.radius = 1.0, .height = 3.0, .n_around = n_around, .n_along = n_along});
  synth::Patch p = synth::bump_patch(blend::bench::pipeline_patch_options(resolution));
  // Tangent to the cylinder (axis z) at (1, 0, 1.5), normal +x.
  auto X = points(p.mesh);
  const MatX3 flat = X;
  for (Eigen::Index i = 0; i < X.rows(); ++i) X.row(i) << 1.01 + flat(i, 2), flat(i, 0), 1.5 + flat(i, 1);
  in.transfer = transfer(p.mesh, in.base);
  return cache.emplace(resolution, std::move(in)).first->second;
}

void common_counters(benchmark::State& state, const Inputs& in, const Mesh& out) {
  state.counters["patch_vertices"] = static_cast<double>(in.transfer.blended.n_vertices());
  state.counters["base_vertices"] = static_cast<double>(in.base.n_vertices());
  state.counters["result_vertices"] = static_cast<double>(out.n_vertices());
}

void BM_Stitch(benchmark::State& state) {
  const Inputs& in = inputs(static_cast<int>(state.range(0)));
  StitchResult r;
  try {
    for (auto _ : state) {
      r = stitch(in.base, in.transfer, {.band = 0.0});
      benchmark::DoNotOptimize(r.mesh.n_vertices());
    }
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  common_counters(state, in, r.mesh);
  state.counters["base_faces_removed"] = r.base_faces_removed;
  state.counters["gap_triangles"] = r.gap_triangles;
}

void run_morph(benchmark::State& state, bool refine) {
  const Inputs& in = inputs(static_cast<int>(state.range(0)));
  MorphOptions o;
  if (refine) o.refine_edge = refine_edge_for(in.transfer);
  MorphResult r;
  double refine_s = 0, morph_s = 0;
  int runs = 0;
  try {
    for (auto _ : state) {
      r = morph(in.base, in.transfer, o);
      refine_s += r.seconds_refine;
      morph_s += r.seconds_morph;
      ++runs;
    }
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  common_counters(state, in, r.mesh);
  state.counters["moved"] = static_cast<double>(r.moved.size());
  state.counters["added"] = r.vertices_added;
  state.counters["refine_s"] = refine_s / std::max(1, runs);
  state.counters["morph_s"] = morph_s / std::max(1, runs);
  state.counters["refine_edge"] = o.refine_edge;
}

void BM_Morph(benchmark::State& state) { run_morph(state, false); }
void BM_MorphRefined(benchmark::State& state) { run_morph(state, true); }

const bool registered = [] {
  std::vector<int64_t> res = {100, 317};  // 10,000 and 100,489 patch vertices
  if (const char* e = std::getenv("BLEND_BENCH_LARGE"); e && std::string(e) == "1")
    res.push_back(1000);  // 1,000,000
  for (int64_t r : res) {
    const int iterations = r >= 300 ? 3 : 10;
    benchmark::RegisterBenchmark("BM_Stitch", BM_Stitch)
        ->Arg(r)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(iterations)
        ->UseRealTime();
    benchmark::RegisterBenchmark("BM_Morph", BM_Morph)
        ->Arg(r)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(iterations)
        ->UseRealTime();
    benchmark::RegisterBenchmark("BM_MorphRefined", BM_MorphRefined)
        ->Arg(r)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(iterations)
        ->UseRealTime();
  }
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
