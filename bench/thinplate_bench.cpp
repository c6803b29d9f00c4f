// Segmentation (stage 1) and thin-plate (stage 2) on generated bump patches
// of about 10k, 100k and (with BLEND_BENCH_LARGE=1) 1M vertices, for the
// cholmod, ldlt and mg-pcg backends (mg-pcg to a relative residual of 1e-8,
// with the near-null space [1 x y z] that the thin-plate hands to it). Generation and the segmentation feeding the
// thin-plate are cached per process and never timed.
//
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295
//   OMP_NUM_THREADS=1 build/bench/thinplate_bench --benchmark_min_time=0.5
//   (environment variables on the same command line as the binary)
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <string>

#include "bench/bench_support.h"
#include "libblend/pipeline/segment.h"
#include "libblend/synth/synth.h"
#include "libblend/pipeline/thinplate.h"

namespace {

const blend::synth::Patch& patch(int resolution) {
  static std::map<int, blend::synth::Patch> cache;
  auto it = cache.find(resolution);
  if (it != cache.end()) return it->second;
  blend::synth::BumpOptions o;
  o.patch.resolution = resolution;
  return cache.emplace(resolution, blend::synth::bump_patch(o)).first->second;
}

const blend::SegmentResult& segmentation(int resolution) {
  static std::map<int, blend::SegmentResult> cache;
  auto it = cache.find(resolution);
  if (it != cache.end()) return it->second;
  return cache.emplace(resolution, blend::segment(patch(resolution).mesh)).first->second;
}

/// 0 cholmod, 1 ldlt, 2 mg-pcg (the thin-plate's defaults: components of at
/// most ThinPlateOptions::multigrid_direct_size unknowns factored directly),
/// 3 mg-pcg with every component in the multigrid.
const char* backend(int64_t i) { return i == 0 ? "cholmod" : i == 1 ? "ldlt" : "mg-pcg"; }

void BM_Segment(benchmark::State& state) {
  const auto& p = patch(static_cast<int>(state.range(0)));
  blend::SegmentOptions o;
  o.solver = backend(state.range(1));
  blend::SegmentResult r;
  for (auto _ : state) {
    r = blend::segment(p.mesh, o);
    benchmark::DoNotOptimize(r.score.data());
  }
  state.SetLabel(o.solver);
  state.counters["vertices"] = static_cast<double>(p.mesh.n_vertices());
  state.counters["features"] = static_cast<double>(r.feature.size());
  state.counters["smoothing_s"] = r.diagnostics.seconds_smoothing;
}

void thin_plate_bench(benchmark::State& state, blend::ThinPlateMethod method) {
  const int res = static_cast<int>(state.range(0));
  const auto& p = patch(res);
  const auto& seg = segmentation(res);
  blend::ThinPlateOptions o;
  o.solver = backend(state.range(1));
  o.method = method;
  o.tolerance = 1e-8;  // iterative backends: the fill's target accuracy
  if (state.range(1) == 3) o.multigrid_direct_size = 0;
  blend::ThinPlateResult r;
  for (auto _ : state) {
    r = blend::thin_plate(p.mesh, seg.feature, o);
    benchmark::DoNotOptimize(r.positions.data());
  }
  state.SetLabel(state.range(1) == 3 ? "mg-pcg, all multigrid" : o.solver);
  const auto& d = r.diagnostics;
  state.counters["vertices"] = static_cast<double>(p.mesh.n_vertices());
  state.counters["free"] = d.free_vertices;
  state.counters["rel_residual"] = d.relative_residual;
  state.counters["refinements"] = d.refinement_steps;
  state.counters["iterations"] = d.iterations;
  state.counters["build_s"] = d.seconds_build;
  state.counters["factor_s"] = d.seconds_factor;
  state.counters["solve_s"] = d.seconds_solve;
  state.counters["converged"] = d.converged;
}

void BM_ThinPlate(benchmark::State& state) {
  thin_plate_bench(state, blend::ThinPlateMethod::Biharmonic);
}
void BM_ThinPlateSplit(benchmark::State& state) {
  thin_plate_bench(state, blend::ThinPlateMethod::Split);
}

// CHOLMOD on one thread and on two: the patch's bumps are separate systems,
// factored and solved in parallel (solvers/linear/cholmod_solver.h).
void BM_ThinPlateThreads(benchmark::State& state) {
  const int res = static_cast<int>(state.range(0));
  const auto& p = patch(res);
  const auto& seg = segmentation(res);
  blend::ThinPlateOptions o;
  o.num_threads = static_cast<int>(state.range(1));
  blend::ThinPlateResult r;
  for (auto _ : state) {
    r = blend::thin_plate(p.mesh, seg.feature, o);
    benchmark::DoNotOptimize(r.positions.data());
  }
  state.SetLabel("cholmod, " + std::to_string(o.num_threads) + " thread(s)");
  state.counters["free"] = r.diagnostics.free_vertices;
  state.counters["components"] = static_cast<double>(seg.components.size());
  state.counters["build_s"] = r.diagnostics.seconds_build;
  state.counters["factor_s"] = r.diagnostics.seconds_factor;
  state.counters["solve_s"] = r.diagnostics.seconds_solve;
}

void sizes(benchmark::internal::Benchmark* b, int backends) {
  // Square patches: resolution² vertices.
  for (int64_t r : blend::bench::sizes({100, 317}, {1000}))
    for (int s = 0; s < backends; ++s) b->Args({r, s});
  b->Unit(benchmark::kMillisecond)->UseRealTime();
}
void sizes2(benchmark::internal::Benchmark* b) { sizes(b, 2); }
void sizes3(benchmark::internal::Benchmark* b) { sizes(b, 3); }
void sizes4(benchmark::internal::Benchmark* b) { sizes(b, 4); }

BENCHMARK(BM_Segment)->Apply(sizes2);
BENCHMARK(BM_ThinPlate)->Apply(sizes4);
BENCHMARK(BM_ThinPlateSplit)->Apply(sizes3);
BENCHMARK(BM_ThinPlateThreads)->Apply([](benchmark::internal::Benchmark* b) {
  for (int64_t r : blend::bench::sizes({100, 317}, {1000}))
    for (int64_t t : {1, 2}) b->Args({r, t});
  b->Unit(benchmark::kMillisecond)->UseRealTime();
});

}  // namespace

BENCHMARK_MAIN();
