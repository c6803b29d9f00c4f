// The whole transfer (libblend/transfer.h: segment → thin-plate → fit →
// reconstruct) of a generated flat bump patch onto a generated cylinder
// (radius 1, the patch tangent to it and wrapped over ~57°), at about 10k
// and 100k patch vertices (1M with BLEND_BENCH_LARGE=1), per reconstruction
// method. Generation is not timed (inputs are cached per process).
//
//   BM_Transfer/<method>/<patch resolution>   wall time of transfer(); the
//   counters are the per-stage seconds (segment, thinplate, fit and its
//   parts, reconstruct and its precompute/solve), ARAP iterations, flipped
//   smooth faces and the vertex counts.
//
// Methods: arap, biharmonic, lattice; BLEND_BENCH_METHODS=a,b,c replaces the
// list (any registered name, e.g. a method of your own linked in here).
// Run with the heap controlled (DESIGN.md §5), e.g. (one line)
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295
//   OPENBLAS_NUM_THREADS=1 build/bench/transfer_bench
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "libblend/reconstruct.h"
#include "libblend/synth.h"
#include "libblend/transfer.h"

namespace {

using namespace blend;

struct Inputs {
  Mesh patch, base;
};

const Inputs& inputs(int resolution) {
  static std::map<int, Inputs> cache;
  auto it = cache.find(resolution);
  if (it != cache.end()) return it->second;
  Inputs in;
  in.base = synth::cylinder({.radius = 1.0, .height = 3.0, .n_around = 384, .n_along = 192});
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.size = 1.0;
  o.patch.seed = 4;
  o.count = 6;
  o.amplitude = 0.04;
  o.sigma = 0.035;
  synth::Patch p = synth::bump_patch(o);
  // Tangent to the cylinder (axis z) at (1, 0, 1.5), normal +x.
  auto X = points(p.mesh);
  const MatX3 flat = X;
  for (Eigen::Index i = 0; i < X.rows(); ++i) X.row(i) << 1.01 + flat(i, 2), flat(i, 0), 1.5 + flat(i, 1);
  in.patch = std::move(p.mesh);
  return cache.emplace(resolution, std::move(in)).first->second;
}

void BM_Transfer(benchmark::State& state, const std::string& method) {
  const Inputs& in = inputs(static_cast<int>(state.range(0)));
  TransferOptions o;
  o.reconstruct.method = method;
  TransferResult r;
  std::map<std::string, double> sum;
  int runs = 0;
  for (auto _ : state) {
    r = transfer(in.patch, in.base, {}, o);
    const auto& s = r.seconds;
    sum["segment"] += s.segment;
    sum["thinplate"] += s.thin_plate;
    sum["fit"] += s.fit;
    sum["fit_placement"] += s.fit_stages.placement;
    sum["fit_region"] += s.fit_stages.region;
    sum["fit_param_patch"] += s.fit_stages.parameterize_patch;
    sum["fit_param_region"] += s.fit_stages.parameterize_region;
    sum["fit_align_map"] += s.fit_stages.align + s.fit_stages.map;
    sum["reconstruct"] += s.reconstruct;
    sum["rec_precompute"] += r.reconstruction.seconds_precompute;
    sum["rec_solve"] += r.reconstruction.seconds_solve;
    // The method's own timings (e.g. the lattice's decimation and skinning).
    for (const auto& [k, v] : r.reconstruction.metrics)
      if (k.find("seconds") != std::string::npos) sum["m." + k] += v;
    ++runs;
  }
  for (const auto& [k, v] : sum) state.counters[k] = v / std::max(1, runs);
  state.counters["patch_vertices"] = static_cast<double>(in.patch.n_vertices());
  state.counters["features"] = static_cast<double>(r.segmentation.feature.size());
  state.counters["iterations"] = r.reconstruction.iterations;
  state.counters["flipped_smooth"] = r.reconstruction.flipped_smooth_faces;
  state.SetLabel(method);
}

std::vector<std::string> methods() {
  std::vector<std::string> m = {"arap", "biharmonic", "lattice"};
  if (const char* e = std::getenv("BLEND_BENCH_METHODS")) {
    m.clear();
    std::stringstream ss(e);
    for (std::string s; std::getline(ss, s, ',');)
      if (!s.empty()) m.push_back(s);
  }
  return m;
}

const bool registered = [] {
  std::vector<int64_t> res = {100, 317};  // 10,000 and 100,489 vertices
  if (const char* e = std::getenv("BLEND_BENCH_LARGE"); e && std::string(e) == "1")
    res.push_back(1000);  // 1,000,000
  for (const auto& m : methods())
    for (int64_t r : res)
      benchmark::RegisterBenchmark(("BM_Transfer/" + m).c_str(), BM_Transfer, m)
          ->Arg(r)
          ->Unit(benchmark::kSecond)
          ->Iterations(r >= 300 ? 1 : 3)
          ->UseRealTime();
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
