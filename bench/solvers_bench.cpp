// Each solver backend's analyze+factor and solve on the screened Laplacian
// M − tL (the segmentation system, t = h̄²) of Loop-subdivided camelhead
// meshes, three right-hand sides (x, y, z) at once.
#include <benchmark/benchmark.h>

#include "bench/bench_support.h"
#include "libblend/core/geometry.h"
#include "libblend/core/laplacian.h"
#include "solvers/linear/linear_solver.h"

namespace {

struct System {
  blend::SparseMatrix A;
  Eigen::MatrixXd B;
};

const System& screened_system(int levels) {
  static std::map<int, System> cache;
  auto it = cache.find(levels);
  if (it != cache.end()) return it->second;
  const auto& mesh = blend::bench::camelhead(levels);
  const double h = blend::mean_edge_length(mesh);
  const blend::SparseMatrix L = blend::cotan_laplacian(mesh);
  const blend::SparseMatrix M = blend::mass_matrix(mesh);
  System s;
  s.A = M - h * h * L;
  s.B = M * Eigen::MatrixXd(blend::points(mesh));
  return cache.emplace(levels, std::move(s)).first->second;
}

const char* backend_name(int64_t i) {
  static const char* names[] = {"cholmod", "ldlt", "cg"};
  return names[i];
}

void BM_Factor(benchmark::State& state) {
  const auto& sys = screened_system(static_cast<int>(state.range(0)));
  const char* name = backend_name(state.range(1));
  for (auto _ : state) {
    auto solver = blend::solvers::make_linear_solver(name);
    solver->compute(sys.A);
    benchmark::DoNotOptimize(solver.get());
  }
  state.SetLabel(name);
  state.counters["unknowns"] = static_cast<double>(sys.A.rows());
}

void BM_Refactor(benchmark::State& state) {
  // Numeric factorization only (pattern analysed once): the cost when only
  // values change.
  const auto& sys = screened_system(static_cast<int>(state.range(0)));
  const char* name = backend_name(state.range(1));
  auto solver = blend::solvers::make_linear_solver(name);
  solver->analyze(sys.A);
  for (auto _ : state) {
    solver->factor(sys.A);
    benchmark::DoNotOptimize(solver.get());
  }
  state.SetLabel(name);
  state.counters["unknowns"] = static_cast<double>(sys.A.rows());
}

void BM_Solve(benchmark::State& state) {
  const auto& sys = screened_system(static_cast<int>(state.range(0)));
  const char* name = backend_name(state.range(1));
  auto solver = blend::solvers::make_linear_solver(name);
  solver->compute(sys.A);
  for (auto _ : state) {
    Eigen::MatrixXd X = solver->solve(sys.B);
    benchmark::DoNotOptimize(X.data());
  }
  const auto& r = solver->last_report();
  state.SetLabel(name);
  state.counters["unknowns"] = static_cast<double>(sys.A.rows());
  state.counters["iterations"] = r.iterations;
  state.counters["rel_residual"] = r.relative_residual;
}

}  // namespace

// Levels 0–2 (11k–182k unknowns) by default; BLEND_BENCH_LARGE=1 adds the
// 727k-unknown level (cg takes minutes there).
int main(int argc, char** argv) {
  const std::vector<int64_t> levels = blend::bench::levels();
  for (int64_t level : levels)
    for (int64_t backend = 0; backend < 3; ++backend) {
      benchmark::RegisterBenchmark("BM_Factor", BM_Factor)->Args({level, backend})
          ->Unit(benchmark::kMillisecond);
      if (backend < 2)
        benchmark::RegisterBenchmark("BM_Refactor", BM_Refactor)->Args({level, backend})
            ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark("BM_Solve", BM_Solve)->Args({level, backend})
          ->Unit(benchmark::kMillisecond);
    }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
