// ARAP (spokes and rims) and biharmonic deformation on Loop-subdivided
// camelhead meshes (levels 0, 1, 2; level 3 with BLEND_BENCH_LARGE=1), 10% of
// the vertices pinned (every 10th vertex), the pinned vertices moved by a
// smooth twist about the mesh's long axis. The libigl and CGAL timings of
// the same problem at level 2 are in docs/deformation.md (cgal_peer_bench
// measures CGAL side by side).
//
//   BM_ArapPrecompute/<level>          cell data + K_ff analysis + factorization
//   BM_ArapIteration/<level>/<threads> one local-global iteration (manual time:
//                                      the mean over 10 iterations of a solve)
//   BM_ArapToTolerance/<level>/<m>     a whole solve from the rest pose to
//                                      relative energy change 1e-6 (at most
//                                      1000 iterations, 2 threads), plain
//                                      (m = 0) or Anderson-accelerated with
//                                      history m; counters: iterations,
//                                      converged, final energy, rejected
//                                      extrapolations
//   BM_BiharmonicPrecompute/<level>, BM_BiharmonicSolve/<level>
//
// Run with the heap controlled (DESIGN.md §5), e.g. (one line)
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295
//   OPENBLAS_NUM_THREADS=1 build/bench/arap_bench
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <map>
#include <numeric>
#include <vector>

#include "bench/bench_support.h"
#include "solvers/deform/arap.h"
#include "solvers/deform/biharmonic.h"

namespace {

using blend::solvers::RowMatX3;
using blend::solvers::RowMatX3i;

using Problem = blend::bench::TwistProblem;
const Problem& problem(int levels) { return blend::bench::camelhead_twist(levels); }

void add_size_counters(benchmark::State& state, const Problem& p) {
  state.counters["vertices"] = static_cast<double>(p.V.rows());
  state.counters["pinned"] = static_cast<double>(p.pinned.size());
}

void BM_ArapPrecompute(benchmark::State& state) {
  const Problem& p = problem(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    blend::solvers::ArapDeformer arap;
    arap.precompute(p.V, p.F, p.pinned);
    benchmark::DoNotOptimize(arap.ready());
  }
  add_size_counters(state, p);
}

void BM_ArapIteration(benchmark::State& state) {
  const Problem& p = problem(static_cast<int>(state.range(0)));
  blend::solvers::ArapOptions o;
  o.num_threads = static_cast<int>(state.range(1));
  o.tolerance = 0.0;
  o.max_iterations = 10;
  blend::solvers::ArapDeformer arap;
  arap.precompute(p.V, p.F, p.pinned, o);
  double local = 0, global = 0, energy = 0;
  int iterations = 0;
  for (auto _ : state) {
    const auto r = arap.solve(p.targets);
    energy = r.energy.back();
    const double total = std::accumulate(r.iteration_seconds.begin(), r.iteration_seconds.end(), 0.0);
    state.SetIterationTime(total / r.iterations);
    local += r.local_step_seconds / (r.iterations + 1);  // the initial local step included
    global += r.global_step_seconds / r.iterations;
    ++iterations;
  }
  add_size_counters(state, p);
  state.counters["threads"] = static_cast<double>(o.num_threads);
  state.counters["local_s"] = local / iterations;
  state.counters["global_s"] = global / iterations;
  state.counters["energy"] = energy;  // after the 10 iterations
}

void BM_ArapToTolerance(benchmark::State& state) {
  const Problem& p = problem(static_cast<int>(state.range(0)));
  blend::solvers::ArapOptions o;
  o.num_threads = 2;
  o.tolerance = 1e-6;
  o.max_iterations = 1000;
  o.anderson = static_cast<int>(state.range(1));
  blend::solvers::ArapDeformer arap;
  arap.precompute(p.V, p.F, p.pinned, o);
  blend::solvers::ArapResult r;
  for (auto _ : state) r = arap.solve(p.targets);
  add_size_counters(state, p);
  state.counters["iterations"] = r.iterations;
  state.counters["converged"] = r.converged ? 1 : 0;
  state.counters["energy"] = r.energy.back();
  state.counters["rejected"] = r.anderson_rejected;
  state.counters["local_s"] = r.local_step_seconds;
  state.counters["global_s"] = r.global_step_seconds;
}

void BM_BiharmonicPrecompute(benchmark::State& state) {
  const Problem& p = problem(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    blend::solvers::BiharmonicDeformer bh;
    bh.precompute(p.V, p.F, p.pinned);
    benchmark::DoNotOptimize(bh.ready());
  }
  add_size_counters(state, p);
}

void BM_BiharmonicSolve(benchmark::State& state) {
  const Problem& p = problem(static_cast<int>(state.range(0)));
  blend::solvers::BiharmonicDeformer bh;
  bh.precompute(p.V, p.F, p.pinned);
  double residual = 0, steps = 0;
  for (auto _ : state) {
    const auto r = bh.solve_targets(p.targets);
    residual = r.relative_residual;
    steps = r.refinement_steps;
  }
  add_size_counters(state, p);
  state.counters["rel_residual"] = residual;
  state.counters["refinement_steps"] = steps;
}

std::vector<int64_t> levels() { return blend::bench::sizes({0, 1, 2}, {3}); }

void register_all() {
  for (int64_t l : levels()) {
    benchmark::RegisterBenchmark("BM_ArapPrecompute", BM_ArapPrecompute)
        ->Arg(l)->Unit(benchmark::kMillisecond)->Iterations(l >= 2 ? 2 : 5);
    for (int64_t t : {1, 2})
      benchmark::RegisterBenchmark("BM_ArapIteration", BM_ArapIteration)
          ->Args({l, t})->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(l >= 2 ? 2 : 5);
    for (int64_t m : {0, 5})
      benchmark::RegisterBenchmark("BM_ArapToTolerance", BM_ArapToTolerance)
          ->Args({l, m})->Unit(benchmark::kSecond)->Iterations(1);
    benchmark::RegisterBenchmark("BM_BiharmonicPrecompute", BM_BiharmonicPrecompute)
        ->Arg(l)->Unit(benchmark::kMillisecond)->Iterations(l >= 2 ? 1 : 3);
    benchmark::RegisterBenchmark("BM_BiharmonicSolve", BM_BiharmonicSolve)
        ->Arg(l)->Unit(benchmark::kMillisecond)->Iterations(l >= 2 ? 2 : 5);
  }
}

}  // namespace

int main(int argc, char** argv) {
  register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
