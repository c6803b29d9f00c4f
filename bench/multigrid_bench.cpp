// Surface multigrid vs cholmod: hierarchy construction, setup
// (factor), solve time to 1e-8 and memory, on camelhead Loop-subdivided
// 0–2 times (3 with BLEND_BENCH_LARGE=1), for
//   Screened    M − tL, t = 100·h²  (3 right-hand sides)
//   BiLaplacian (L M⁻¹ L)_ff, the two boundary rings fixed (3 right-hand
//               sides, as the thin-plate fill of x, y, z)
//   ConstrainedLaplacian  −L_ff of the ARAP global step, the same free set
//   BiLaplacianFill  the thin-plate fill of a disc-shaped hole (60 % of a
//               grid's area) in generated grids of 10k to 4M free unknowns
// Solvers: 0 cholmod, 1 geometric multigrid (mg-pcg on the decimation
// hierarchy; split solver for the bi-Laplacian), 2 algebraic (aggregation;
// split solver for the bi-Laplacian), and for the bi-Laplacian mg-pcg on
// Q_ff itself with the aggregation's near-null space 3 [1 x y z],
// 4 degree 2 (polynomial_near_null), 5 the constant only, 6 [1 x y z] with
// fourth_order_multigrid_options.
//
// Memory: this binary interposes malloc/free and counts live heap bytes, so
// "peak_MB" is the peak of live allocations during setup + solve above the
// live bytes before it ("setup_peak_MB" during the setup alone), and
// "kept_MB" what the solver still holds after
// solve (factor / hierarchy). Independent of glibc's trimming, unlike RSS.
//
// BLEND_BENCH_HUGE=1 adds the screened system at level 4 (2.9M vertices,
// cholmod and algebraic multigrid). BLEND_MG_INNER_TOL=t sets the split
// bi-Laplacian solver's inner tolerance (default 1e-8) and BLEND_MG_REPLACE=k
// its residual replacement period (default 5; 0 off), BLEND_MG_BOUNDARY=0
// turns its boundary correction (set_boundary) off; BLEND_MG_MESH=name puts
// another shared mesh (e.g. alligator.obj) in camelhead's place, and with
// BLEND_BENCH_LARGE=1 adds its level 4 to the bi-Laplacian; BLEND_MG_STRENGTH=s
// and BLEND_MG_STEPS=d set the aggregation strength (default 0.08) and the
// smoother degree (default 2) of the near-null variants 3–6; with
// BLEND_BENCH_LARGE=1 / BLEND_BENCH_HUGE=1 the fill adds 1.0M / 4.0M unknowns.
//
// Run with the heap controlled (DESIGN.md §5):
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295
//   build-mg/bench/multigrid_bench   (same command line, tunables first)
#include <benchmark/benchmark.h>
#include <malloc.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>

#include "bench/bench_support.h"
#include "libblend/core/geometry.h"
#include "libblend/core/hierarchy.h"
#include "libblend/core/laplacian.h"
#include "libblend/core/topology.h"
#include "libblend/synth/synth.h"
#include "solvers/common/timer.h"
#include "solvers/linear/linear_solver.h"
#include "solvers/multigrid/multigrid.h"
#include "solvers/multigrid/split_bilaplacian.h"

// ---- heap accounting (malloc interposition) ---------------------------------

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void __libc_free(void*);
void* __libc_memalign(size_t, size_t);
}

namespace {
std::atomic<long long> g_live{0}, g_peak{0};
inline void note_alloc(void* p) {
  if (!p) return;
  const long long now = g_live.fetch_add(static_cast<long long>(malloc_usable_size(p))) +
                        static_cast<long long>(malloc_usable_size(p));
  long long peak = g_peak.load(std::memory_order_relaxed);
  while (now > peak && !g_peak.compare_exchange_weak(peak, now)) {
  }
}
inline void note_free(void* p) {
  if (p) g_live.fetch_sub(static_cast<long long>(malloc_usable_size(p)));
}
}  // namespace

extern "C" {
void* malloc(size_t n) {
  void* p = __libc_malloc(n);
  note_alloc(p);
  return p;
}
void* calloc(size_t a, size_t b) {
  void* p = __libc_calloc(a, b);
  note_alloc(p);
  return p;
}
void* realloc(void* q, size_t n) {
  note_free(q);
  void* p = __libc_realloc(q, n);
  if (p) {
    note_alloc(p);
  } else if (q && n != 0) {
    note_alloc(q);  // failed: q still live
  }
  return p;
}
void free(void* p) {
  note_free(p);
  __libc_free(p);
}
void* memalign(size_t a, size_t n) {
  void* p = __libc_memalign(a, n);
  note_alloc(p);
  return p;
}
void* aligned_alloc(size_t a, size_t n) { return memalign(a, n); }
int posix_memalign(void** out, size_t a, size_t n) {
  void* p = memalign(a, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}

namespace blend::bench {
namespace {

using solvers::SpMat;


/// A(rows, cols).
SpMat submatrix(const SpMat& A, const std::vector<int>& rows, const std::vector<int>& cols) {
  std::vector<int> rmap(static_cast<std::size_t>(A.rows()), -1), cmap(static_cast<std::size_t>(A.cols()), -1);
  for (std::size_t k = 0; k < rows.size(); ++k) rmap[static_cast<std::size_t>(rows[k])] = static_cast<int>(k);
  for (std::size_t k = 0; k < cols.size(); ++k) cmap[static_cast<std::size_t>(cols[k])] = static_cast<int>(k);
  std::vector<Triplet> t;
  for (Eigen::Index j = 0; j < A.outerSize(); ++j) {
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      const int r = rmap[static_cast<std::size_t>(it.row())], c = cmap[static_cast<std::size_t>(j)];
      if (r >= 0 && c >= 0) t.emplace_back(r, c, it.value());
    }
  }
  SpMat S(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cols.size()));
  S.setFromTriplets(t.begin(), t.end());
  return S;
}

SpMat submatrix(const SpMat& A, const std::vector<int>& idx) { return submatrix(A, idx, idx); }

/// The systems' mesh: camelhead.off, or the shared mesh BLEND_MG_MESH names
/// (e.g. alligator.obj), Loop-subdivided `level` times.
const Mesh& mesh_at(int level) {
  const char* e = std::getenv("BLEND_MG_MESH");
  return subdivided(e != nullptr && *e != 0 ? e : "camelhead.off", level);
}

const MeshHierarchy& hierarchy(int level) {
  static std::map<int, std::unique_ptr<MeshHierarchy>> cache;
  auto& slot = cache[level];
  if (!slot) slot = std::make_unique<MeshHierarchy>(build_hierarchy(mesh_at(level)));
  return *slot;
}

struct System {
  SpMat A;           ///< the matrix solved
  Eigen::MatrixXd B; ///< n×3
  SpMat K;           ///< bi-Laplacian only: −L_ff
  Eigen::VectorXd mass;
  std::vector<int> free;
  Eigen::MatrixXd points;  ///< bi-Laplacian only: positions of the free vertices
  SpMat Lfk;                 ///< bi-Laplacian only: L(free, fixed)
  Eigen::VectorXd mass_fixed;  ///< bi-Laplacian only: masses of the fixed vertices
};

System screened_system(int level) {
  const Mesh& m = mesh_at(level);
  const double h = mean_edge_length(m);
  System s;
  s.A = mass_matrix(m) - 100.0 * h * h * cotan_laplacian(m);
  s.B = mass_matrix(m) * MatX3(points(m));
  return s;
}

/// Vertices of `m` that are not on a boundary loop or next to one: the
/// boundary and one ring are fixed (the thin-plate's two clamped rings).
std::vector<int> free_of_two_rings(const Mesh& m, std::vector<int>& known) {
  std::vector<int> seeds;
  for (const auto& loop : boundary_loops(m)) seeds.insert(seeds.end(), loop.begin(), loop.end());
  known = k_ring(m, seeds, 1);
  std::vector<char> is(m.n_vertices(), 0);
  for (int k : known) is[static_cast<std::size_t>(k)] = 1;
  std::vector<int> free;
  for (int i = 0; i < static_cast<int>(m.n_vertices()); ++i) {
    if (!is[static_cast<std::size_t>(i)]) free.push_back(i);
  }
  return free;
}

System bilaplacian_system(int level) {
  const Mesh& m = mesh_at(level);
  const SpMat L = cotan_laplacian(m);
  const Eigen::VectorXd md = mass_diagonal(m);
  std::vector<int> known;
  System s;
  s.free = free_of_two_rings(m, known);
  const SpMat Q = L * md.cwiseInverse().asDiagonal() * L;
  s.A = submatrix(Q, s.free);
  s.K = submatrix(SpMat(-L), s.free);
  s.mass = md(s.free);
  s.Lfk = submatrix(L, s.free, known);
  s.mass_fixed = md(known);
  // −Q_fk y_k for y = the positions of the fixed ring (thin-plate fill).
  MatX3 Y = MatX3::Zero(static_cast<Eigen::Index>(m.n_vertices()), 3);
  const ConstPointsMap V = points(m);
  for (int k : known) Y.row(k) = V.row(k);
  const Eigen::MatrixXd QY = Q * Eigen::MatrixXd(Y);
  s.B = -QY(s.free, Eigen::all);
  s.points = V(s.free, Eigen::all);
  return s;
}

/// The ARAP global step's system: −L_ff, the boundary and one ring fixed
/// (the bi-Laplacian's free set), right-hand side −L_fk x_k for the fixed
/// positions plus M_f times a smooth field (3 columns).
System constrained_system(int level) {
  const Mesh& m = mesh_at(level);
  const SpMat L = cotan_laplacian(m);
  const Eigen::VectorXd md = mass_diagonal(m);
  const ConstPointsMap V = points(m);
  std::vector<int> known;
  System s;
  s.free = free_of_two_rings(m, known);
  s.A = submatrix(SpMat(-L), s.free);
  MatX3 Y = MatX3::Zero(static_cast<Eigen::Index>(m.n_vertices()), 3);
  for (int k : known) Y.row(k) = V.row(k);
  const Eigen::MatrixXd LY = L * Eigen::MatrixXd(Y);
  s.B = LY(s.free, Eigen::all);
  for (std::size_t k = 0; k < s.free.size(); ++k) {
    s.B.row(static_cast<Eigen::Index>(k)).array() += md[s.free[k]] * std::sin(3.0 * V(s.free[k], 0));
  }
  return s;
}

/// The thin-plate fill of a hole: an nx × nx grid of the unit square, the
/// vertices inside the centred disc of 60 % of its area free, the rest
/// fixed at a smooth non-polynomial height field (3 right-hand sides).
System fill_system(int nx) {
  static std::map<int, std::unique_ptr<System>> cache;
  auto& slot = cache[nx];
  if (slot) return *slot;
  const Mesh m = synth::plane({.nx = nx, .ny = nx});
  const SpMat L = cotan_laplacian(m);
  const Eigen::VectorXd md = mass_diagonal(m);
  const ConstPointsMap V = points(m);
  const double r2 = 0.6 / 3.14159265358979;
  System s;
  std::vector<int> known;
  for (int i = 0; i < static_cast<int>(m.n_vertices()); ++i) {
    (V.row(i).head<2>().squaredNorm() < r2 ? s.free : known).push_back(i);
  }
  const SpMat Q = L * md.cwiseInverse().asDiagonal() * L;
  s.A = submatrix(Q, s.free);
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(V.rows(), 3);
  for (int k : known) {
    const double x = V(k, 0), y = V(k, 1);
    Y(k, 0) = std::sin(4.0 * x) * std::cos(3.0 * y);
    Y(k, 1) = std::cosh(x) * std::sin(2.0 * y);
    Y(k, 2) = (x * x + y * y) * (x * x + y * y);
  }
  const Eigen::MatrixXd QY = Q * Y;
  s.B = -QY(s.free, Eigen::all);
  s.points = V(s.free, Eigen::all);
  slot = std::make_unique<System>(s);
  return s;
}

solvers::LinearSolverOptions tight() {
  solvers::LinearSolverOptions o;
  o.tolerance = 1e-8;
  return o;
}

void BM_Hierarchy(benchmark::State& state) {
  const int level = static_cast<int>(state.range(0));
  const Mesh& m = mesh_at(level);
  for (auto _ : state) {
    const long long before = g_live.load();
    g_peak.store(before);
    const Timer t0;
    MeshHierarchy h = build_hierarchy(m);
    state.counters["build_s"] = t0.seconds();
    state.counters["decimate_s"] = h.decimation_seconds;
    state.counters["project_s"] = h.projection_seconds;
    state.counters["levels"] = static_cast<double>(h.level_vertices.size());
    state.counters["kept_MB"] = static_cast<double>(g_live.load() - before) / 1e6;
    state.counters["peak_MB"] = static_cast<double>(g_peak.load() - before) / 1e6;
  }
  state.counters["vertices"] = static_cast<double>(m.n_vertices());
}

// The environment's overrides of multigrid options: BLEND_MG_STRENGTH,
// BLEND_MG_STEPS, BLEND_MG_CYCLE (V, W or K), BLEND_MG_FILTER (0: off).
solvers::MultigridOptions tuned(solvers::MultigridOptions mo) {
  if (const char* e = std::getenv("BLEND_MG_STRENGTH")) mo.aggregation.strength = std::atof(e);
  if (const char* e = std::getenv("BLEND_MG_STEPS")) mo.smoothing_steps = std::atoi(e);
  if (const char* e = std::getenv("BLEND_MG_FILTER")) mo.aggregation.filter = std::string(e) != "0";
  if (const char* e = std::getenv("BLEND_MG_CYCLE")) {
    const std::string c(e);
    mo.cycle = c == "W" ? solvers::MultigridCycle::W
             : c == "K" ? solvers::MultigridCycle::K
                        : solvers::MultigridCycle::V;
  }
  return mo;
}

void run(benchmark::State& state, System (*make)(int), bool bilaplacian) {
  const int level = static_cast<int>(state.range(0));
  const int which = static_cast<int>(state.range(1));
  const System sys = make(level);
  if (which == 1) (void)hierarchy(level);  // built outside the timing (BM_Hierarchy times it)
  for (auto _ : state) {
    const long long before = g_live.load();
    g_peak.store(before);
    std::unique_ptr<solvers::LinearSolver> s;
    if (which == 0) {
      s = solvers::make_linear_solver("cholmod", tight());
    } else if (bilaplacian && which >= 3) {
      // Multigrid on Q_ff itself, the aggregation told the bi-Laplacian's
      // near-null space (3: [1 x y z], 4: plus the quadratic monomials,
      // 5: none — the constant only).
      solvers::MultigridOptions mo{.pcg = true};
      if (which == 6) mo = solvers::fourth_order_multigrid_options();
      mo = tuned(mo);
      auto mg = std::make_unique<solvers::MultigridSolver>(tight(), mo);
      if (which != 5) {
        mg->set_near_null_space(solvers::polynomial_near_null(sys.points, which == 4 ? 2 : 1));
      }
      s = std::move(mg);
    } else if (bilaplacian) {
      std::optional<solvers::MultigridHierarchy> h;
      if (which == 1) h = solvers::restrict_hierarchy(hierarchy(level).prolongation, sys.free);
      solvers::SplitBiLaplacianOptions so;
      if (const char* e = std::getenv("BLEND_MG_INNER_TOL")) so.inner_tolerance = std::atof(e);
      if (const char* e = std::getenv("BLEND_MG_REPLACE")) so.residual_replacement = std::atoi(e);
      auto split = std::make_unique<solvers::SplitBiLaplacianSolver>(tight(), sys.K, sys.mass, std::move(h), so);
      const char* boundary = std::getenv("BLEND_MG_BOUNDARY");
      if (!(boundary && std::string(boundary) == "0")) split->set_boundary(sys.Lfk, sys.mass_fixed);
      s = std::move(split);
    } else if (which == 1) {
      s = make_geometric_multigrid(hierarchy(level), sys.free, tight(), tuned({.pcg = true}));
    } else {
      s = std::make_unique<solvers::MultigridSolver>(tight(), tuned({.pcg = true}));
    }
    Timer t0;
    s->compute(sys.A);
    const double setup = t0.seconds();
    const long long setup_peak = g_peak.load() - before;
    t0.restart();
    const Eigen::MatrixXd X = s->solve(sys.B);
    const double solve = t0.seconds();
    benchmark::DoNotOptimize(X.data());
    state.counters["setup_s"] = setup;
    state.counters["solve_s"] = solve;
    state.counters["total_s"] = setup + solve;
    state.counters["iterations"] = s->last_report().iterations;
    state.counters["rel_residual"] = s->last_report().relative_residual;
    state.counters["converged"] = s->last_report().converged ? 1 : 0;
    state.counters["peak_MB"] = static_cast<double>(g_peak.load() - before) / 1e6;
    state.counters["setup_peak_MB"] = static_cast<double>(setup_peak) / 1e6;
    state.counters["kept_MB"] = static_cast<double>(g_live.load() - before) / 1e6 -
                                static_cast<double>(X.size() * 8) / 1e6;
    if (const auto* split = dynamic_cast<const solvers::SplitBiLaplacianSolver*>(s.get())) {
      state.counters["inner_iterations"] = static_cast<double>(split->inner_iterations());
      state.counters["boundary_columns"] = static_cast<double>(split->boundary_columns());
    }
    if (const auto* mg = dynamic_cast<const solvers::MultigridSolver*>(s.get())) {
      state.counters["levels"] = static_cast<double>(mg->level_sizes().size());
      state.counters["operator_complexity"] = mg->operator_complexity();
      state.counters["coarse_ratio"] = mg->level_sizes().size() > 1
                                           ? static_cast<double>(mg->level_sizes()[0]) /
                                                 static_cast<double>(mg->level_sizes()[1])
                                           : 0.0;
    }
  }
  state.counters["unknowns"] = static_cast<double>(sys.A.rows());
  static const char* labels[] = {"cholmod",
                                 bilaplacian ? "split, mg-geometric" : "mg-geometric",
                                 bilaplacian ? "split, mg-algebraic" : "mg-algebraic",
                                 "mg-algebraic, near-null [1 x y z]",
                                 "mg-algebraic, near-null degree 2",
                                 "mg-algebraic, constant near-null",
                                 "mg-algebraic, [1 x y z], fourth-order options"};
  state.SetLabel(labels[which]);
}

void BM_Screened(benchmark::State& state) { run(state, screened_system, false); }
void BM_ConstrainedLaplacian(benchmark::State& state) { run(state, constrained_system, false); }
void BM_BiLaplacian(benchmark::State& state) { run(state, bilaplacian_system, true); }
void BM_BiLaplacianFill(benchmark::State& state) { run(state, fill_system, true); }

void args_levels(benchmark::internal::Benchmark* b) {
  for (int64_t l : levels()) b->Args({l});
}
void args_levels_solvers(benchmark::internal::Benchmark* b) {
  for (int64_t l : levels()) {
    for (int64_t s : {0, 1, 2}) b->Args({l, s});
  }
  // Level 4 (2.9M vertices) on request: cholmod and algebraic only (the
  // decimation hierarchy would take many minutes).
  if (const char* e = std::getenv("BLEND_BENCH_HUGE"); e && std::string(e) == "1") {
    b->Args({4, 0});
    b->Args({4, 2});
  }
}

BENCHMARK(BM_Hierarchy)->Apply(args_levels)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Screened)->Apply(args_levels_solvers)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ConstrainedLaplacian)->Apply(args_levels_solvers)->Iterations(1)->Unit(benchmark::kMillisecond);
// The multigrid bi-Laplacian at level 2 (181,745 unknowns) takes minutes
// per multigrid solver: only with BLEND_BENCH_LARGE=1, so the default
// bench/run stays short.
void args_bilaplacian(benchmark::internal::Benchmark* b) {
  for (int64_t l : levels()) {
    for (int64_t s : {0, 1, 2, 3})
      if (s == 0 || s == 3 || l < 2 || large()) b->Args({l, s});
  }
  // Another mesh (BLEND_MG_MESH) has fewer vertices than camelhead:
  // level 4 too, cholmod and the algebraic split solver.
  if (const char* e = std::getenv("BLEND_MG_MESH"); e != nullptr && *e != 0 && large()) {
    b->Args({4, 0});
    b->Args({4, 2});
  }
}
// Grids of 128², 400², 580², 1290² and 2580² vertices: about 10k, 96k, 202k,
// 1.0M and 4.0M free unknowns (the last two with BLEND_BENCH_LARGE=1 / _HUGE=1).
// Solvers: 0 cholmod, 3 near-null [1 x y z] with the default options,
// 6 the same with fourth_order_multigrid_options (what the thin-plate uses),
// and up to 96k: 4 degree 2, 5 constant only (hundreds of iterations).
void args_fill(benchmark::internal::Benchmark* b) {
  std::vector<int64_t> sizes = {128, 400, 580};
  if (large()) sizes.push_back(1290);
  if (const char* e = std::getenv("BLEND_BENCH_HUGE"); e && std::string(e) == "1") sizes.push_back(2580);
  for (int64_t nx : sizes)
    for (int64_t s : {0, 3, 6, 4, 5})
      if ((s != 4 && s != 5) || nx <= 400) b->Args({nx, s});
}

BENCHMARK(BM_BiLaplacian)->Apply(args_bilaplacian)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BiLaplacianFill)->Apply(args_fill)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace blend::bench

BENCHMARK_MAIN();
