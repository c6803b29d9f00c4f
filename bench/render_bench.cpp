// The software renderer (render/render.h) on a generated torus of about 10k,
// 100k and 1M triangles, default options (800×600, supersample 2, so
// 1600×1200 samples), plain grey and with a per-vertex scalar + wireframe;
// plus write_png of the resulting image. The mesh is built once per size
// and never timed.
//
//   BM_Render/<faces>          render() with the item's default colour
//   BM_RenderScalar/<faces>    render() with a scalar (viridis) and wireframe
//   BM_WritePng                write_png of an 800×600 rendering
//
// Run (one line):
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295
//   OPENBLAS_NUM_THREADS=1 build/bench/render_bench
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>

#include "render/render.h"
#include "libblend/core/mesh.h"

namespace {

using namespace blend;

/// Torus with nu × nv quads split in two (2·nu·nv triangles), R = 1, r = 0.35.
Mesh torus(int nu, int nv) {
  MatX3 V(static_cast<Eigen::Index>(nu) * nv, 3);
  MatX3i F(2 * static_cast<Eigen::Index>(nu) * nv, 3);
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * pi * i / nu, v = 2 * pi * j / nv;
      V.row(i * nv + j) << (1 + 0.35 * std::cos(v)) * std::cos(u),
          (1 + 0.35 * std::cos(v)) * std::sin(u), 0.35 * std::sin(v);
    }
  Eigen::Index f = 0;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const int a = i * nv + j, b = ((i + 1) % nu) * nv + j;
      const int c = ((i + 1) % nu) * nv + (j + 1) % nv, d = i * nv + (j + 1) % nv;
      F.row(f++) << a, b, c;
      F.row(f++) << a, c, d;
    }
  return make_mesh(V, F);
}

/// Torus of about `faces` triangles (nu = 2 nv), cached.
const Mesh& mesh(int faces) {
  static std::map<int, std::unique_ptr<Mesh>> cache;
  auto& slot = cache[faces];
  if (!slot) {
    const int nv = std::max(3, static_cast<int>(std::lround(std::sqrt(faces / 4.0))));
    slot = std::make_unique<Mesh>(torus(2 * nv, nv));
  }
  return *slot;
}

void BM_Render(benchmark::State& state) {
  const Mesh& m = mesh(static_cast<int>(state.range(0)));
  const std::vector<io::RenderItem> items = {{.mesh = &m}};
  for (auto _ : state) benchmark::DoNotOptimize(io::render(items));
  state.counters["faces"] = static_cast<double>(m.n_faces());
}

void BM_RenderScalar(benchmark::State& state) {
  const Mesh& m = mesh(static_cast<int>(state.range(0)));
  std::vector<double> s(m.n_vertices());
  for (auto v : m.vertices()) s[v.idx()] = m.point(v)[0];
  const std::vector<io::RenderItem> items = {{.mesh = &m, .scalar = s, .wireframe = true}};
  io::RenderOptions o;
  o.colorbar = true;
  for (auto _ : state) benchmark::DoNotOptimize(io::render(items, o));
  state.counters["faces"] = static_cast<double>(m.n_faces());
}

void BM_WritePng(benchmark::State& state) {
  const Mesh& m = mesh(100000);
  const io::Image img = io::render({{.mesh = &m}});
  const auto path = std::filesystem::temp_directory_path() / "blend-render-bench.png";
  for (auto _ : state) io::write_png(img, path);
  state.counters["bytes"] = static_cast<double>(std::filesystem::file_size(path));
  std::filesystem::remove(path);
}

BENCHMARK(BM_Render)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderScalar)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WritePng)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
