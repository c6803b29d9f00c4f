// The whole fit (libblend/pipeline/fit.h: placement, region, both parameterizations,
// alignment, mapping) of a flat thin-plate of n vertices onto a cylinder
// whose resolution matches the thin-plate's, n ≈ 10k and 100k (1M with
// BLEND_BENCH_LARGE=1). Counters give the per-stage seconds of the last run.
// Second argument: 0 = region seeded from the references, 1 = from the
// thin-plate's footprint (FitOptions::footprint_region).
//
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295 \
//     OPENBLAS_NUM_THREADS=1 build/bench/fit_bench
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <string>

#include "bench/bench_support.h"
#include "libblend/pipeline/fit.h"
#include "libblend/synth/synth.h"

namespace {

struct Input {
  blend::Mesh plate, base;
};

// Thin-plate: a flat square of side 1 with `side` vertices per side, tangent
// to a cylinder of radius 2 (axis z) at x = 2.01 and facing +x. Base: the
// cylinder with about the same edge length.
const Input& input(int side) {
  static std::map<int, Input> cache;
  auto it = cache.find(side);
  if (it != cache.end()) return it->second;
  Input in;
  in.plate = blend::synth::plane({.size_x = 1.0, .size_y = 1.0, .nx = side, .ny = side});
  auto P = blend::points(in.plate);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double u = P(i, 0), v = P(i, 1);
    P.row(i) << 2.01, u, v + 1.0;
  }
  const double h = 1.0 / (side - 1);
  const int around = static_cast<int>(std::ceil(2 * M_PI * 2.0 / h));
  const int along = static_cast<int>(std::ceil(2.0 / h)) + 1;
  in.base = blend::synth::cylinder({.radius = 2.0, .height = 2.0, .n_around = around, .n_along = along});
  return cache.emplace(side, std::move(in)).first->second;
}

void BM_Fit(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  blend::FitResult r;
  blend::FitOptions o;
  o.footprint_region = state.range(1) == 1;
  for (auto _ : state) {
    r = blend::fit_thin_plate(in.plate, in.base, {}, o);
    benchmark::DoNotOptimize(r.fitted.n_vertices());
  }
  state.counters["plate_vertices"] = static_cast<double>(in.plate.n_vertices());
  state.counters["base_vertices"] = static_cast<double>(in.base.n_vertices());
  state.counters["region_vertices"] = static_cast<double>(r.region.mesh.n_vertices());
  state.counters["growths"] = r.region_growths;
  state.counters["s_placement"] = r.seconds.placement;
  state.counters["s_region"] = r.seconds.region;
  state.counters["s_param_patch"] = r.seconds.parameterize_patch;
  state.counters["s_param_region"] = r.seconds.parameterize_region;
  state.counters["s_align"] = r.seconds.align;
  state.counters["s_map"] = r.seconds.map;
  state.counters["region_iterations"] = r.region_uv.report.iterations;
}

}  // namespace

int main(int argc, char** argv) {
  // 10k, 100k (1M) thin-plate vertices.
  for (int64_t s : blend::bench::sizes({100, 317}, {1000}))
    for (int footprint : {0, 1}) {
      // The reference-seeded region at 100k+ is slow (docs/performance.md):
      // only with --large.
      if (footprint == 0 && s >= 300 && !blend::bench::large()) continue;
      benchmark::RegisterBenchmark("BM_Fit", BM_Fit)->Args({s, footprint})
          ->Unit(benchmark::kMillisecond)->Iterations(1);
    }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
