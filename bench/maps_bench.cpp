// Displacement maps: apply-map on a base coarser than the map, with and
// without refinement (libblend/maps/displacement.h). Arg: the base plane's
// vertices along a side; the map is a 65² bump patch's at the automatic
// resolution.
#include <benchmark/benchmark.h>

#include "bench/bench_support.h"
#include "libblend/maps/displacement.h"
#include "libblend/synth/synth.h"

using namespace blend;

namespace {

const MakeMapResult& bump_map() {
  static const MakeMapResult m = [] {
    synth::BumpOptions o;
    o.patch.resolution = 65;
    o.count = 3;
    const synth::Patch p = synth::bump_patch(o);
    return make_displacement_map(p.mesh, make_mesh(p.support, faces(p.mesh)), p.feature_mask, {});
  }();
  return m;
}

void BM_ApplyMap(benchmark::State& state, bool refine) {
  const int n = static_cast<int>(state.range(0));
  const Mesh base = synth::plane({.size_x = 2, .size_y = 2, .nx = n, .ny = n});
  const DisplacementMap& map = bump_map().map;
  ApplyMapOptions o;
  o.at_vertex = (n / 2) * n + n / 2;
  if (refine) o.refine_edge = refine_edge_for(map);
  ApplyMapResult r;
  for (auto _ : state) {
    r = apply_displacement_map(base, map, o);
    benchmark::DoNotOptimize(r.mesh.n_vertices());
  }
  state.counters["base_vertices"] = n * n;
  state.counters["vertices_added"] = r.diagnostics.vertices_added;
  state.counters["deviation_rel"] = r.diagnostics.deviation_max_relative;
}

}  // namespace

BENCHMARK_CAPTURE(BM_ApplyMap, plain, false)->Arg(11)->Arg(41)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_ApplyMap, refined, true)->Arg(11)->Arg(41)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
