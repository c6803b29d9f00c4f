// Assembly of the discrete operators on Loop-subdivided camelhead meshes.
#include <benchmark/benchmark.h>

#include "bench/bench_support.h"
#include "libblend/core/laplacian.h"

namespace {

void BM_CotanLaplacian(benchmark::State& state) {
  const auto& mesh = blend::bench::camelhead(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    auto L = blend::cotan_laplacian(mesh);
    benchmark::DoNotOptimize(L.valuePtr());
  }
  state.counters["vertices"] = static_cast<double>(mesh.n_vertices());
  state.counters["vertices/s"] = benchmark::Counter(
      static_cast<double>(mesh.n_vertices()), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_MassMatrix(benchmark::State& state) {
  const auto& mesh = blend::bench::camelhead(static_cast<int>(state.range(0)));
  const auto type = state.range(1) == 0 ? blend::MassType::Barycentric : blend::MassType::Voronoi;
  for (auto _ : state) {
    auto M = blend::mass_matrix(mesh, type);
    benchmark::DoNotOptimize(M.valuePtr());
  }
  state.counters["vertices"] = static_cast<double>(mesh.n_vertices());
  state.SetLabel(type == blend::MassType::Voronoi ? "voronoi" : "barycentric");
}

}  // namespace

int main(int argc, char** argv) {
  for (int64_t level : blend::bench::levels()) {
    benchmark::RegisterBenchmark("BM_CotanLaplacian", BM_CotanLaplacian)->Arg(level)
        ->Unit(benchmark::kMillisecond);
    for (int64_t type : {0, 1})
      benchmark::RegisterBenchmark("BM_MassMatrix", BM_MassMatrix)->Args({level, type})
          ->Unit(benchmark::kMillisecond);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
