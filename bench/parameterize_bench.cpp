// ARAP parameterization (solvers/deform/arap_param.h) on camelhead.off
// Loop-subdivided 0–2 times (11k, 45k, 181k vertices): Tutte
// initialisation, precompute (frames, stiffness, analysis + factorization)
// and one local-global iteration (local step + 2-column back-substitution +
// flip-preventing line search), timed separately, on 1 and 2 threads; and
// BM_ToTolerance/<levels>/<m>: the whole solve from the Tutte start to the
// default relative tolerance (1e-6), 2 threads, plain (m = 0) or
// Anderson-accelerated with history m (iterations, energy, extrapolations
// taken / refused as counters).
//
// libigl's timings of the same problem, the anchor of these numbers, are in
// docs/parameterization.md.
//
// Run with a controlled heap (DESIGN.md §5):
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295 \
//     build/bench/parameterize_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>

#include <cstdlib>
#include <string>

#include "bench/bench_support.h"
#include "libblend/core/mesh.h"
#include "solvers/deform/arap_param.h"

namespace {

using blend::solvers::ArapParameterizer;
using blend::solvers::ArapParamOptions;
using blend::solvers::MatX2;
using blend::solvers::MatX3d;
using blend::solvers::MatX3int;

struct Input {
  MatX3d V;
  MatX3int F;
};

const Input& input(int levels) {
  static std::map<int, Input> cache;
  auto it = cache.find(levels);
  if (it != cache.end()) return it->second;
  const auto& m = blend::bench::camelhead(levels);
  return cache.emplace(levels, Input{MatX3d(blend::points(m)), blend::faces(m)}).first->second;
}

void set_counters(benchmark::State& state, const Input& in) {
  state.counters["vertices"] = static_cast<double>(in.V.rows());
  state.counters["threads"] = static_cast<double>(state.range(1));
}

// Precompute alone: validation, frames, cotangent stiffness, CHOLMOD
// analysis and factorization of the pinned (n−1)×(n−1) system. Plane start,
// so no initial map is computed alongside.
void BM_Precompute(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    ArapParameterizer p;
    p.precompute(in.V, in.F,
                 {.init = blend::solvers::ArapInit::plane,
                  .threads = static_cast<int>(state.range(1))});
    benchmark::DoNotOptimize(p.ready());
  }
  set_counters(state, in);
}

// Initialisation alone: Tutte embedding (uniform weights, boundary on a
// circle), its own analysis + factorization + solve, computed by
// initialize() (the object was precomputed with the plane start, so nothing
// was started in advance).
void BM_TutteInit(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  ArapParameterizer q;
  for (auto _ : state) {
    state.PauseTiming();
    q = ArapParameterizer();
    // threads = 1: nothing started in advance, Tutte computed on demand.
    q.precompute(in.V, in.F, {.threads = 1});
    state.ResumeTiming();
    MatX2 uv = q.initialize();
    benchmark::DoNotOptimize(uv.data());
  }
  set_counters(state, in);
}

// What a caller waits for before the first iteration: precompute() +
// initialize() with the default Tutte start (libigl's harmonic init +
// precompute is the matching pair). With 2 threads the Tutte factorization
// runs alongside the global system's.
void BM_PrecomputeAndInit(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    ArapParameterizer p;
    p.precompute(in.V, in.F, {.threads = static_cast<int>(state.range(1))});
    MatX2 uv = p.initialize();
    benchmark::DoNotOptimize(uv.data());
  }
  set_counters(state, in);
}

// One local-global iteration (global solve, line search, local step +
// energy), measured as the mean over 10 iterations from the Tutte start.
void BM_Iteration(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  constexpr int kIterations = 10;
  ArapParameterizer p;
  p.precompute(in.V, in.F,
               {.max_iterations = kIterations, .relative_tolerance = 0.0,
                .threads = static_cast<int>(state.range(1)), .record_history = false});
  const MatX2 start = p.initialize();
  double total = 0, local = 0, global = 0, line = 0;
  int iters = 0;
  for (auto _ : state) {
    state.PauseTiming();
    MatX2 uv = start;
    state.ResumeTiming();
    const auto r = p.solve(uv);
    state.PauseTiming();
    total += r.solve_seconds;
    local += r.local_seconds;
    global += r.global_seconds;
    line += r.line_search_seconds;
    iters += r.iterations;
    state.ResumeTiming();
  }
  set_counters(state, in);
  state.counters["s_per_it"] = total / iters;
  state.counters["local_s_per_it"] = local / iters;
  state.counters["global_s_per_it"] = global / iters;
  state.counters["line_s_per_it"] = line / iters;
}

// Times solve() from p's initial map, which is computed once, untimed;
// returns the last report.
blend::solvers::ArapParamReport solves_from_the_start(benchmark::State& state, ArapParameterizer& p) {
  const MatX2 start = p.initialize();
  blend::solvers::ArapParamReport r;
  for (auto _ : state) {
    state.PauseTiming();
    MatX2 uv = start;
    state.ResumeTiming();
    r = p.solve(uv);
  }
  return r;
}

void BM_ToTolerance(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  ArapParameterizer p;
  p.precompute(in.V, in.F,
               {.threads = 2, .record_history = false, .anderson = static_cast<int>(state.range(1))});
  const blend::solvers::ArapParamReport r = solves_from_the_start(state, p);
  state.counters["vertices"] = static_cast<double>(in.V.rows());
  state.counters["iterations"] = r.iterations;
  state.counters["converged"] = r.converged ? 1 : 0;
  state.counters["energy"] = r.energy;
  state.counters["flipped"] = r.flipped;
  state.counters["taken"] = r.anderson_accepted;
  state.counters["refused"] = r.anderson_rejected;
}

// BM_Converge/<levels>/<method>: from the Tutte start to the default
// relative tolerance (1e-6) or 1000 iterations, 1 thread. method 0: ARAP with
// the flip-free line search; 1: ARAP + barrier (ParamEnergy::arap_barrier,
// default weight and threshold); 2: symmetric Dirichlet (SLIM); 3: plain Liu
// et al. (no line search, triangles may flip; libigl's iteration). Counters:
// the ARAP energy of the result, flipped triangles, iterations, seconds per
// iteration and in all (solve only; precompute and init not included), the
// smallest step and the number of shortened steps.
void BM_Converge(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  ArapParamOptions o{.threads = 1, .record_history = false};
  switch (state.range(1)) {
    case 1: o.energy = blend::solvers::ParamEnergy::arap_barrier; break;
    case 2: o.energy = blend::solvers::ParamEnergy::symmetric_dirichlet; break;
    case 3: o.line_search = false; break;
    default: break;
  }
  if (const char* e = std::getenv("BLEND_BENCH_MAX_ITERATIONS")) o.max_iterations = std::atoi(e);
  if (const char* e = std::getenv("BLEND_BENCH_ANDERSON")) o.anderson = std::atoi(e);
  if (const char* e = std::getenv("BLEND_BENCH_INIT")) {
    const std::string s = e;
    o.init = s == "lscm"       ? blend::solvers::ArapInit::lscm
             : s == "harmonic" ? blend::solvers::ArapInit::harmonic
                               : blend::solvers::ArapInit::tutte;
  }
  if (const char* e = std::getenv("BLEND_BENCH_BARRIER_WEIGHT")) o.barrier_weight = std::atof(e);
  if (const char* e = std::getenv("BLEND_BENCH_BARRIER_AREA")) o.barrier_area = std::atof(e);
  ArapParameterizer p;
  p.precompute(in.V, in.F, o);
  if (const char* dir = std::getenv("BLEND_BENCH_DUMP"); dir && *dir) {
    // The start, for a peer library timed on the same map (with the mesh of
    // bench_support.h's dump_twist).
    const MatX2 start = p.initialize();
    const std::string path = std::string(dir) + "/uv0-" + std::to_string(state.range(0)) + ".txt";
    if (std::FILE* f = std::fopen(path.c_str(), "w")) {
      for (Eigen::Index v = 0; v < start.rows(); ++v) std::fprintf(f, "%.17g %.17g\n", start(v, 0), start(v, 1));
      std::fclose(f);
    }
  }
  const blend::solvers::ArapParamReport r = solves_from_the_start(state, p);
  state.counters["vertices"] = static_cast<double>(in.V.rows());
  state.counters["arap_energy"] = r.arap_energy;
  state.counters["objective"] = r.energy;
  state.counters["flipped"] = r.flipped;
  state.counters["iterations"] = r.iterations;
  state.counters["converged"] = r.converged ? 1 : 0;
  state.counters["s_per_it"] = r.seconds_per_iteration();
  state.counters["s_total"] = r.solve_seconds;
  state.counters["min_step"] = r.min_step;
  state.counters["limited"] = r.limited_steps;
  state.counters["init"] = static_cast<double>(r.init_used);
}

void args(benchmark::internal::Benchmark* b) {
  for (int64_t levels : blend::bench::levels())
    for (int threads : {1, 2}) b->Args({levels, threads});
  b->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_Precompute)->Apply(args);
BENCHMARK(BM_TutteInit)->Apply(args);
BENCHMARK(BM_PrecomputeAndInit)->Apply(args);
BENCHMARK(BM_Iteration)->Apply(args);
BENCHMARK(BM_ToTolerance)
    ->ArgsProduct({{0, 1, 2}, {0, 5}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_Converge)
    ->ArgsProduct({blend::bench::levels(), {0, 1, 2, 3}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
