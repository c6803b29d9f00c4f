// The whole transfer (libblend/pipeline/transfer.h: segment → thin-plate → fit →
// reconstruct) of the generated pipeline problem of bench/bench_support.h
// (a flat bump patch tangent to a cylinder base of about as many vertices,
// wrapped over ~57°), at 10,000 and 100,489 patch vertices (1M with
// BLEND_BENCH_LARGE=1), per reconstruction method. The inputs are cached on
// disk and in memory: generation is not timed.
//
//   BM_Transfer/<method>/<patch resolution>   wall time of transfer(); the
//   counters are the stage breakdown of TransferResult::seconds
//   (TransferTimings with its FitTimings) averaged over the runs:
//     s_validate, s_segment, s_thinplate, s_fit (= s_fit_placement +
//     s_fit_region + s_fit_param_patch + s_fit_param_region + s_fit_align +
//     s_fit_map + the fit's own checks), s_reconstruct (with rec_precompute,
//     rec_solve and the method's own m.*seconds*), s_total;
//   plus ARAP iterations, whether it converged and its final energy
//   (rec_energy), flipped smooth faces, vertex counts, region growths and the
//   heap counters of bench/heap_stats.h (alloc_MiB, heap_peak_MiB,
//   rss_peak_MiB).
//
//   BM_Transfer/arap-plain/<resolution>   the same with plain local-global
//   iterations (no Anderson acceleration) in the fit's flattenings and the
//   reconstruction's ARAP, and the segmentation's smoothing factored by
//   cholmod: the configuration before those defaults, for a same-run
//   comparison.
//
// Methods: arap, biharmonic, lattice; BLEND_BENCH_METHODS=a,b,c replaces the
// list (any registered name, e.g. a method of your own linked in here).
// Run with the heap controlled (DESIGN.md §5), e.g. (one line)
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295
//   OPENBLAS_NUM_THREADS=1 build/bench/transfer_bench
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "bench/heap_stats.h"
#include "libblend/pipeline/reconstruct.h"
#include "libblend/pipeline/transfer.h"

namespace {

using namespace blend;

void BM_Transfer(benchmark::State& state, const std::string& method, bool plain) {
  const auto& in = blend::bench::pipeline_input(static_cast<int>(state.range(0)));
  TransferOptions o;
  o.reconstruct.method = method;
  if (plain) {
    o.reconstruct.arap.anderson = 0;
    o.fit.parameterize.arap.anderson = 0;
    o.segment.solver = "cholmod";
  }
  TransferResult r;
  std::map<std::string, double> sum;
  int runs = 0;
  blend::bench::heap::StageMeter meter;
  for (auto _ : state) {
    meter.start();
    r = transfer(in.patch, in.base, {}, o);
    meter.stop();
    const auto& s = r.seconds;
    sum["s_validate"] += s.validate;
    sum["s_segment"] += s.segment;
    sum["s_thinplate"] += s.thin_plate;
    sum["s_fit"] += s.fit;
    sum["s_fit_placement"] += s.fit_stages.placement;
    sum["s_fit_region"] += s.fit_stages.region;
    sum["s_fit_param_patch"] += s.fit_stages.parameterize_patch;
    sum["s_fit_param_region"] += s.fit_stages.parameterize_region;
    sum["s_fit_align"] += s.fit_stages.align;
    sum["s_fit_map"] += s.fit_stages.map;
    sum["s_reconstruct"] += s.reconstruct;
    sum["s_rec_prepare"] += s.reconstruct_prepare;
    sum["s_total"] += s.total;
    sum["rec_precompute"] += r.reconstruction.seconds_precompute;
    sum["rec_solve"] += r.reconstruction.seconds_solve;
    // The method's own timings (e.g. the lattice's decimation and skinning).
    for (const auto& [k, v] : r.reconstruction.metrics)
      if (k.find("seconds") != std::string::npos) sum["m." + k] += v;
    ++runs;
  }
  for (const auto& [k, v] : sum) state.counters[k] = v / std::max(1, runs);
  meter.report(state);
  const double n = static_cast<double>(in.patch.n_vertices());
  state.counters["vertices_per_s"] =
      benchmark::Counter(n * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["patch_vertices"] = n;
  state.counters["base_vertices"] = static_cast<double>(in.base.n_vertices());
  state.counters["region_vertices"] = static_cast<double>(r.fit.region.mesh.n_vertices());
  state.counters["region_growths"] = r.fit.region_growths;
  state.counters["features"] = static_cast<double>(r.segmentation.feature.size());
  state.counters["iterations"] = r.reconstruction.iterations;
  state.counters["converged"] = r.reconstruction.converged ? 1 : 0;
  if (!r.reconstruction.energy.empty()) state.counters["rec_energy"] = r.reconstruction.energy.back();
  state.counters["flipped_smooth"] = r.reconstruction.flipped_smooth_faces;
  state.counters["uv_iterations"] = r.fit.patch_uv.report.iterations;
  state.counters["uv_energy"] = r.fit.patch_uv.report.energy;
  state.SetLabel(plain ? method + " (plain ARAP, cholmod smoothing)" : method);
}

const bool registered = [] {
  for (const auto& m : blend::bench::reconstruction_methods())
    for (bool plain : {false, true}) {
      if (plain && m != "arap") continue;
      const std::string name = "BM_Transfer/" + m + (plain ? "-plain" : "");
      for (int64_t r : blend::bench::pipeline_resolutions())
        benchmark::RegisterBenchmark(name.c_str(), BM_Transfer, m, plain)
            ->Arg(r)
            ->Unit(benchmark::kSecond)
            ->Iterations(r >= 300 ? 1 : 3)
            ->UseRealTime()
            ->MeasureProcessCPUTime();
    }
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
