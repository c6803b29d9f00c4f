// Every stage of the transfer pipeline on its own, on the generated
// pipeline problem of bench/bench_support.h (flat bump patch of res²
// vertices tangent to a cylinder base of about as many vertices), res = 100
// and 317 (10,000 and 100,489 patch vertices; 1000 = 1M with
// BLEND_BENCH_LARGE=1). Each stage starts from the cached results of the
// stages before it (segmentation, thin-plate and fitted thin-plate on disk;
// the fit's region / UV maps / alignment in memory, computed once per
// process), so only the stage itself is timed.
//
//   BM_Segment/<res>                 segment(P)                     (stage 1)
//   BM_ThinPlate/<res>               thin_plate(P, I_feature)       (stage 2)
//   BM_Placement/<res>               auto_references(𝒫, base)       (stage 3)
//   BM_Region/<res>                  extract_region, geodesic, footprint seeds and the
//                                    fit's final radius             (stage 4)
//   BM_ParameterizePatch/<res>       parameterize(𝒫), the fit's options (LSCM start)
//   BM_ParameterizeRegion/<res>      parameterize(region)           (stage 5)
//   BM_Align/<model>/<res>           procrustes_2d | align_2d (Ceres, rigid | scale)
//                                    on the fit's references + applying it to every
//                                    thin-plate UV vertex           (stage 6)
//   BM_Map/<res>                     map_barycentric                (stage 7)
//   BM_Reconstruct/<method>/<res>    reconstruct() through the method registry
//                                    (arap, biharmonic, lattice; BLEND_BENCH_METHODS
//                                    replaces the list)             (stage 8)
// Merging (stage 9) is in merge_bench.
//
// Time: wall (UseRealTime) and process CPU time (all threads). Counters:
//   vertices_per_s   the stage's input vertices (see each) per wall second
//   iterations       of the stage's nonlinear solver where it has one
//   alloc_MiB        bytes allocated by one run of the stage
//   heap_peak_MiB    the stage's peak live heap above its start level
//   rss_peak_MiB     the process's resident high-water mark (ru_maxrss) so far
// (bench/heap_stats.h explains the memory numbers.)
//
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295 \
//     OPENBLAS_NUM_THREADS=1 build/bench/stages_bench
#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "bench/heap_stats.h"
#include "libblend/pipeline/fit.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/mapping.h"
#include "libblend/pipeline/parameterize.h"
#include "libblend/pipeline/placement.h"
#include "libblend/pipeline/reconstruct.h"
#include "libblend/pipeline/region.h"
#include "libblend/pipeline/segment.h"
#include "libblend/core/spatial.h"
#include "libblend/pipeline/thinplate.h"
#include "libblend/pipeline/align.h"

namespace {

using namespace blend;
namespace bb = blend::bench;

int res_of(const benchmark::State& state) { return static_cast<int>(state.range(0)); }

void finish(benchmark::State& state, const bb::heap::StageMeter& meter, double vertices) {
  state.counters["vertices_per_s"] =
      benchmark::Counter(vertices * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["vertices"] = vertices;
  meter.report(state);
}

void BM_Segment(benchmark::State& state) {
  const auto& in = bb::pipeline_input(res_of(state));
  bb::heap::StageMeter meter;
  SegmentResult r;
  for (auto _ : state) {
    meter.start();
    r = segment(in.patch);
    meter.stop();
    benchmark::DoNotOptimize(r.score.data());
  }
  finish(state, meter, static_cast<double>(in.patch.n_vertices()));
  state.counters["features"] = static_cast<double>(r.feature.size());
}

void BM_ThinPlate(benchmark::State& state) {
  const auto& in = bb::pipeline_input(res_of(state));
  const auto& tp = bb::pipeline_thin_plate(res_of(state));
  bb::heap::StageMeter meter;
  ThinPlateResult r;
  for (auto _ : state) {
    meter.start();
    r = thin_plate(in.patch, tp.segmentation.feature);
    meter.stop();
    benchmark::DoNotOptimize(r.positions.data());
  }
  finish(state, meter, static_cast<double>(in.patch.n_vertices()));
  state.counters["free"] = static_cast<double>(tp.segmentation.feature.size());
}

// Vertices: the thin-plate's (one nearest-base query each) — the base's
// k-d tree build is included.
void BM_Placement(benchmark::State& state) {
  const auto& in = bb::pipeline_input(res_of(state));
  const auto& tp = bb::pipeline_thin_plate(res_of(state));
  bb::heap::StageMeter meter;
  std::vector<Reference> refs;
  for (auto _ : state) {
    meter.start();
    refs = auto_references(tp.thin_plate, in.base);
    meter.stop();
    benchmark::DoNotOptimize(refs.data());
  }
  finish(state, meter, static_cast<double>(tp.thin_plate.n_vertices()));
  state.counters["base_vertices"] = static_cast<double>(in.base.n_vertices());
  state.counters["references"] = static_cast<double>(refs.size());
}

// The fit's last region: footprint seeds (nearest base vertex of every
// thin-plate vertex + the references' seeds), each with the final radius.
// Vertices: the region's.
void BM_Region(benchmark::State& state) {
  const auto& in = bb::pipeline_input(res_of(state));
  const auto& tp = bb::pipeline_thin_plate(res_of(state));
  const FitResult& fit = bb::pipeline_fit(res_of(state));
  std::vector<int> seeds = reference_seeds(in.base, fit.references);
  {
    const PointTree tree(points(in.base));
    const auto P = points(tp.thin_plate);
    for (Eigen::Index i = 0; i < P.rows(); ++i) seeds.push_back(tree.nearest(P.row(i).transpose()).index);
    std::sort(seeds.begin(), seeds.end());
    seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
  }
  RegionOptions ro;
  ro.method = RegionMethod::Geodesic;
  ro.radius = fit.region_radius;
  ro.seed_radius.assign(seeds.size(), ro.radius);
  bb::heap::StageMeter meter;
  Region r;
  for (auto _ : state) {
    meter.start();
    r = extract_region(in.base, seeds, ro);
    meter.stop();
    benchmark::DoNotOptimize(r.base_vertex.data());
  }
  finish(state, meter, static_cast<double>(r.mesh.n_vertices()));
  state.counters["seeds"] = static_cast<double>(seeds.size());
  state.counters["growths"] = fit.region_growths;
}

void parameterize_bench(benchmark::State& state, const Mesh& mesh, const char* what) {
  ParameterizeOptions po = FitOptions{}.parameterize;
  if (std::string(what) == "patch") po.arap.init = FitOptions{}.patch_init;
  po.what = what;
  bb::heap::StageMeter meter;
  ParameterizeResult r;
  for (auto _ : state) {
    meter.start();
    r = parameterize(mesh, po);
    meter.stop();
    benchmark::DoNotOptimize(r.uv.data());
  }
  finish(state, meter, static_cast<double>(mesh.n_vertices()));
  state.counters["iterations"] = r.report.iterations;
  state.counters["energy"] = r.report.energy;
  state.counters["init_s"] = r.report.init_seconds;
  state.counters["precompute_s"] = r.report.precompute_seconds;
  state.counters["solve_s"] = r.report.solve_seconds;
  state.SetLabel(std::string("init ") + solvers::to_string(r.report.init_used));
}

void BM_ParameterizePatch(benchmark::State& state) {
  const FitResult& fit = bb::pipeline_fit(res_of(state));
  const auto& tp = bb::pipeline_thin_plate(res_of(state));
  const Mesh plate = fit.patch_flipped ? reversed_faces(tp.thin_plate) : tp.thin_plate;
  parameterize_bench(state, plate, "patch");
}

void BM_ParameterizeRegion(benchmark::State& state) {
  parameterize_bench(state, bb::pipeline_fit(res_of(state)).region.mesh, "base region");
}

// model: 0 procrustes (closed form), 1 Ceres rigid, 2 Ceres scale (similarity
// with the stretch penalty). (The stretch and warp models refuse these
// references at 100k: the 20 closest pairs lie along the line of contact of
// a flat patch and a cylinder, nearly collinear.)
// Vertices: the thin-plate UV vertices the transform is applied to.
void BM_Align(benchmark::State& state, int model) {
  const FitResult& fit = bb::pipeline_fit(res_of(state));
  const auto& refs = fit.references;
  std::vector<int> local(bb::pipeline_input(res_of(state)).base.n_vertices(), -1);
  for (std::size_t i = 0; i < fit.region.base_vertex.size(); ++i)
    local[static_cast<std::size_t>(fit.region.base_vertex[i])] = static_cast<int>(i);
  MatX2 src(static_cast<Eigen::Index>(refs.size()), 2), dst(src.rows(), 2);
  for (std::size_t i = 0; i < refs.size(); ++i) {
    src.row(static_cast<Eigen::Index>(i)) = fit.patch_uv.uv.row(refs[i].patch_vertex);
    dst.row(static_cast<Eigen::Index>(i)) = fit.region_uv.uv.row(local[static_cast<std::size_t>(refs[i].base_vertex)]);
  }
  solvers::AlignOptions ao;
  if (model == 2) ao.model = solvers::AlignModel::scale;
  bb::heap::StageMeter meter;
  MatX2 aligned;
  double rms = 0;
  int iterations = 0;
  for (auto _ : state) {
    meter.start();
    try {
      if (model == 0) {
        const auto p = solvers::procrustes_2d(src, dst);
        aligned = p.transform.apply_rows(fit.patch_uv.uv);
        rms = p.rms;
      } else {
        const auto a = solvers::align_2d(src, dst, {}, ao);
        aligned = a.transform.apply_rows(fit.patch_uv.uv);
        rms = a.rms;
        iterations = a.iterations;
      }
    } catch (const std::exception& e) {
      state.SkipWithError(e.what());
      break;
    }
    meter.stop();
    benchmark::DoNotOptimize(aligned.data());
  }
  finish(state, meter, static_cast<double>(fit.patch_uv.uv.rows()));
  state.counters["references"] = static_cast<double>(refs.size());
  state.counters["iterations"] = iterations;
  state.counters["rms"] = rms;
}

// Vertices: the thin-plate's (one point location each).
void BM_Map(benchmark::State& state) {
  const FitResult& fit = bb::pipeline_fit(res_of(state));
  const MatX3i F = faces(fit.region.mesh);
  const auto X = points(fit.region.mesh);
  bb::heap::StageMeter meter;
  MapResult r;
  for (auto _ : state) {
    meter.start();
    r = map_barycentric(fit.aligned_uv, fit.region_uv.uv, F, X);
    meter.stop();
    benchmark::DoNotOptimize(r.positions.data());
  }
  finish(state, meter, static_cast<double>(fit.aligned_uv.rows()));
  state.counters["region_faces"] = static_cast<double>(F.rows());
  state.counters["outside"] = static_cast<double>(r.outside.size());
}

// tail: ReconstructOptions::tail_anchor_fraction (negative: the default).
void BM_Reconstruct(benchmark::State& state, const std::string& method, double tail = -1.0) {
  const auto& in = bb::pipeline_input(res_of(state));
  const auto& tp = bb::pipeline_thin_plate(res_of(state));
  const MatX3 fitted = points(bb::pipeline_fitted(res_of(state)));
  ReconstructOptions o;
  o.method = method;
  if (tail >= 0.0) o.tail_anchor_fraction = tail;
  bb::heap::StageMeter meter;
  ReconstructResult r;
  for (auto _ : state) {
    meter.start();
    try {
      r = reconstruct(in.patch, tp.thin_plate, fitted, tp.segmentation.smooth, o, &tp.segmentation.components);
    } catch (const std::exception& e) {
      state.SkipWithError(e.what());
      break;
    }
    meter.stop();
    benchmark::DoNotOptimize(r.positions.data());
  }
  finish(state, meter, static_cast<double>(in.patch.n_vertices()));
  state.counters["iterations"] = r.iterations;
  state.counters["precompute_s"] = r.seconds_precompute;
  state.counters["solve_s"] = r.seconds_solve;
  state.counters["flipped_smooth"] = r.flipped_smooth_faces;
  state.counters["tail_anchors"] = r.metrics.count("tail_anchors") ? r.metrics.at("tail_anchors") : 0.0;
  state.SetLabel(method);
}

template <typename Fn>
void add(const std::string& name, Fn&& fn, int64_t res, int heavy_iterations = 1) {
  auto* b = benchmark::RegisterBenchmark(name.c_str(), std::forward<Fn>(fn));
  b->Arg(res)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
  // 10k: Google Benchmark picks the count (min time); larger: fixed.
  if (res >= 300) b->Iterations(heavy_iterations);
  else b->MinTime(bb::quick() ? 0.01 : 0.3);
}

}  // namespace

int main(int argc, char** argv) {
  for (int64_t res : bb::pipeline_resolutions()) {
    add("BM_Segment", BM_Segment, res);
    add("BM_ThinPlate", BM_ThinPlate, res);
    add("BM_Placement", BM_Placement, res, 3);
    add("BM_Region", BM_Region, res, 3);
    add("BM_ParameterizePatch", BM_ParameterizePatch, res);
    add("BM_ParameterizeRegion", BM_ParameterizeRegion, res);
    const char* models[] = {"procrustes", "ceres_rigid", "ceres_scale"};
    for (int m = 0; m < 3; ++m)
      add(std::string("BM_Align/") + models[m], [m](benchmark::State& s) { BM_Align(s, m); }, res, 5);
    add("BM_Map", BM_Map, res, 3);
    for (const auto& method : bb::reconstruction_methods())
      add("BM_Reconstruct/" + method, [method](benchmark::State& s) { BM_Reconstruct(s, method); }, res);
    // The paper's ARAP (no tail anchors), beside the default in the same run.
    add("BM_Reconstruct/arap-tail0", [](benchmark::State& s) { BM_Reconstruct(s, "arap", 0.0); }, res);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
