#pragma once
// Multigrid for sparse SPD systems A X = B, in the mesh-agnostic solver
// layer. Two backends behind the LinearSolver interface:
//
//   "multigrid"  stand-alone cycles x ← x + C(b − A x) until the relative
//                residual meets the tolerance;
//   "mg-pcg"     conjugate gradients preconditioned by one cycle C (the
//                cycle is symmetric, so C is a valid CG preconditioner).
//
// C is a V-, W- or K-cycle over a hierarchy of prolongations
// P_l (n_l × n_{l+1}, level 0 finest) with Galerkin coarse operators
// A_{l+1} = P_lᵀ A_l P_l, Jacobi-preconditioned Chebyshev smoothing (the
// same polynomial before and after the coarse correction) and a sparse
// Cholesky solve on the coarsest level. The prolongations come from one of:
//
//   * geometry: a MultigridHierarchy handed to the constructor, e.g.
//     blend::build_hierarchy() (libblend/core/hierarchy.h: mesh decimation plus
//     barycentric prolongation by projection, in the spirit of Liu et al.
//     2021 and Wiersma et al. 2023). Its finest size must equal the system
//     size; for a system restricted to free unknowns (Dirichlet constraints)
//     pass restrict_hierarchy(h, free) — constraints by restriction.
//   * the matrix alone: smoothed aggregation (Vaněk, Mandel, Brezina 1996),
//     built in factor() when no hierarchy was given. This is what
//     make_linear_solver("multigrid" | "mg-pcg") creates, so every stage that
//     takes a backend name (FixedQuadratic, ARAP, biharmonic, ...) can run on
//     multigrid without knowing about meshes.
//     With a near-null space of several vectors (set_near_null_space, e.g.
//     [1 x y z] for the bi-Laplacian) each aggregate gets several coarse
//     unknowns, and the smoothed prolongation P = T − ω D⁻¹ A T is applied
//     through A instead of being stored.
//
// Cost: factor() is O(nnz) per level (Galerkin products, eigenvalue
// estimate, aggregation) plus the coarsest factorization; one cycle is
// O(nnz(A)·(2·smoothing_steps + 2)) summed over levels (≈ 1.3× the finest;
// the K-cycle visits each coarse level up to twice per visit of the finer).
// Memory is linear: the level matrices, prolongations in two layouts and
// five n_l × k work blocks per level for k columns solved together, k ≤ 4,
// sized by the first solve (memory_bytes() tells).
//
// Threads: the smoother, residual, restriction and prolongation kernels run
// row-parallel on `threads` threads of the shared pool
// (solvers/common/parallel.h); every row is computed by exactly one thread
// with the same arithmetic whatever the partition, and dot products are
// serial, so results are bit-identical for any thread count.
//
// Reporting: last_report() (iterations = cycles / CG iterations, max over
// columns; converged only when every column met the tolerance with its true
// residual) and residual_history() (relative residual after each
// cycle / iteration, per column). Hitting max_iterations, a NaN or a
// diverging residual ends the solve with converged = false; never throws.
//
// Errors (SolverError, "multigrid: ..." / "mg-pcg: ..."), besides the shared
// checks of linear_solver.h: a hierarchy whose sizes do not chain or whose
// finest size differs from the system, non-finite prolongation entries,
// a coarsest level that is not positive definite (reported as
// "not positive definite"), invalid MultigridOptions.
//
// Not thread-safe (one object per thread); not copyable or movable.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "solvers/linear/spd_solver_base.h"

namespace blend::solvers {

/// Prolongations of a multigrid hierarchy: prolongations[l] is
/// n_l × n_{l+1} (fine rows, coarse columns), level 0 the finest; levels()
/// = prolongations.size() + 1. Rows of a geometric prolongation hold the
/// barycentric weights of a fine vertex on the coarse surface (sum 1).
struct MultigridHierarchy {
  std::vector<SpMat> prolongations;

  int levels() const { return static_cast<int>(prolongations.size()) + 1; }
  /// n_0 (0 for an empty hierarchy).
  Eigen::Index fine_size() const {
    return prolongations.empty() ? 0 : prolongations.front().rows();
  }
  /// Throws SolverError unless consecutive sizes chain
  /// (P_l.cols() == P_{l+1}.rows()) and every entry is finite.
  void validate() const;
};

/// Dirichlet constraints by restriction: the hierarchy of the system
/// restricted to the unknowns `free` (indices into level 0, unique, in
/// range; row k of the result is free[k]). Keeps those rows of P_0, then
/// drops, level by level, the coarse unknowns that are fixed themselves
/// (injected from a removed unknown: a weight ≥ 1 − 1e−9 in a removed row,
/// as for decimation survivors) or left without fine support (a zero or
/// dependent column would make the Galerkin operator singular). Throws
/// SolverError on invalid indices. O(nnz of the hierarchy).
MultigridHierarchy restrict_hierarchy(const MultigridHierarchy& hierarchy,
                                      const std::vector<int>& free);

/// Smoothed-aggregation coarsening from the matrix alone.
struct AggregationOptions {
  /// j is a strong neighbour of i when |a_ij| >= strength·sqrt(a_ii·a_jj).
  double strength = 0.08;
  /// Stop coarsening when a level has at most this many unknowns (>= 1).
  int coarse_size = 400;
  /// At most this many levels, finest included (>= 1).
  int max_levels = 20;
  /// Smooth the tentative prolongation with ω = prolongation_damping / λ_max(D⁻¹A)
  /// (4/3 is the classical choice; 0 gives plain aggregation).
  double prolongation_damping = 4.0 / 3.0;
  /// With a near-null space of several vectors: on each aggregate the
  /// vectors are orthonormalised in order (Gram–Schmidt), and a vector whose
  /// remainder is at most this fraction of its norm there (numerically in
  /// the span of the previous ones, e.g. z on a flat region) adds no coarse
  /// unknown. In [0, 1).
  double null_tolerance = 1e-8;
  /// Scalar aggregation (no near-null space): build the aggregates and
  /// smooth the prolongation with the filtered matrix — A with every
  /// off-diagonal entry that is not a strong negative coupling added to the
  /// diagonal (row sums kept). Coarse operators stay Pᵀ A P of the true A.
  /// Keeps the iteration count from growing with the mesh size on meshes
  /// with obtuse triangles, whose cotangent weights are positive
  /// off-diagonal entries (docs/multigrid.md). A level whose filtered
  /// diagonal is not positive is aggregated unfiltered.
  bool filter = true;
};

/// Hierarchy of smoothed-aggregation prolongations for A (full or lower
/// storage; only the lower triangle is read; SPD, positive diagonal).
/// Deterministic. O(nnz) per level.
MultigridHierarchy aggregation_hierarchy(const SpMat& A, const AggregationOptions& options = {});
/// The same with a near-null space (n × k, k >= 1; see
/// MultigridSolver::set_near_null_space): every aggregate gets up to k
/// coarse unknowns.
MultigridHierarchy aggregation_hierarchy(const SpMat& A, const Eigen::MatrixXd& near_null,
                                         const AggregationOptions& options = {});

/// V: one coarse visit per level; W: two; K: on every level between the
/// finest and the coarsest, the coarse correction is up to two steps of a
/// Krylov method preconditioned by that level's own cycle (Notay &
/// Vassilevski 2008; the second step only when the first left more than a
/// quarter of the residual). K makes the cycle nonlinear, so "mg-pcg" then
/// runs flexible CG. It pays off where the two-level convergence is weak
/// (the bi-Laplacian with a near-null space, whose V-cycle iteration count
/// grows with the size); on Laplacians it changes little and costs more
/// per cycle.
enum class MultigridCycle { V, W, K };

struct MultigridOptions {
  /// false: stand-alone cycles ("multigrid"); true: CG preconditioned by one
  /// cycle ("mg-pcg").
  bool pcg = false;
  MultigridCycle cycle = MultigridCycle::V;
  /// Degree of the Chebyshev smoother before and after the coarse
  /// correction (>= 1).
  int smoothing_steps = 2;
  /// The smoother damps the eigenvalues of D⁻¹A in [λ_max/ratio, λ_max]
  /// (> 1; λ_max estimated by power iteration, times 1.1).
  double chebyshev_ratio = 30.0;
  /// Threads for the row-parallel kernels (>= 1).
  int threads = 2;
  /// Levels with fewer rows run their kernels on one thread (>= 0).
  int parallel_min_rows = 4096;
  /// Cycles / CG iterations when LinearSolverOptions::max_iterations is 0.
  int default_max_iterations = 200;
  /// Algebraic hierarchies: renumber the finest level breadth-first
  /// (Cuthill–McKee) in factor() before aggregating, for memory locality of
  /// the kernels; solve() takes and returns the caller's numbering. Changes
  /// the aggregation (so iteration counts), not the answer beyond the
  /// tolerance. A geometric hierarchy keeps the caller's numbering.
  bool reorder = true;
  /// Algebraic hierarchies: connected components of A's graph with at most
  /// this many unknowns are factored directly (CHOLMOD) instead of entering
  /// the hierarchy; 0 (the default) keeps every unknown in the multigrid.
  /// Below a few hundred thousand unknowns a sparse Cholesky factor is
  /// cheaper than the hierarchy plus its iterations (docs/multigrid.md,
  /// "Small components"), so a system of several holes gets the faster
  /// method per hole. The solves are exact on those components; iterations
  /// and residual_history() count the multigrid part (1 when everything is
  /// direct). Renumbers the unknowns breadth-first even when `reorder` is
  /// off (the components are found that way).
  int direct_component_size = 0;
  /// Aggregation parameters (used only without a geometric hierarchy).
  AggregationOptions aggregation{};
};

class MultigridSolver final : public SpdSolverBase {
 public:
  /// Algebraic: the hierarchy is built from A by smoothed aggregation in
  /// every factor(). Throws SolverError for invalid options.
  explicit MultigridSolver(const LinearSolverOptions& options = {},
                           const MultigridOptions& mg = {});
  /// Geometric: uses `hierarchy` (validated here; its fine size must equal
  /// the size of every system factored later, else factor() throws).
  MultigridSolver(const LinearSolverOptions& options, const MultigridOptions& mg,
                  MultigridHierarchy hierarchy);
  ~MultigridSolver() override;
  MultigridSolver(const MultigridSolver&) = delete;
  MultigridSolver& operator=(const MultigridSolver&) = delete;

  /// "mg-pcg" when MultigridOptions::pcg, else "multigrid".
  std::string name() const override { return mg_.pcg ? "mg-pcg" : "multigrid"; }
  const MultigridOptions& multigrid_options() const { return mg_; }
  /// True when constructed with a geometric hierarchy.
  bool geometric() const { return geometric_.has_value(); }

  /// Near-null space for the algebraic hierarchy: n × k vectors (rows in
  /// the caller's numbering of the next factored systems) that A maps to
  /// small values — the functions the coarse levels must represent. Empty
  /// (the default) means the constant vector, right for Laplacian-like
  /// systems. For a fourth-order system such as the bi-Laplacian
  /// (L M⁻¹ L)_ff, pass [1, x, y, z] of the unknowns' vertices: locally
  /// linear functions have near-zero bi-Laplacian energy, and without them
  /// the coarse levels cannot represent the smooth error (smoothed
  /// aggregation for fourth-order problems, Vaněk, Mandel, Brezina 1996).
  /// Each aggregate then gets up to k coarse unknowns (Gram–Schmidt,
  /// AggregationOptions::null_tolerance). Ignored by geometric hierarchies.
  /// Takes effect at the next factor()/compute(); throws SolverError for
  /// non-finite entries; factor() throws if the row count differs from the
  /// system size.
  void set_near_null_space(Eigen::MatrixXd near_null);
  const Eigen::MatrixXd& near_null_space() const { return near_null_; }

  /// Unknowns per level of the last factor() (finest first): the
  /// multigrid part only (empty when every component was factored directly).
  std::vector<Eigen::Index> level_sizes() const;
  /// Unknowns of the last factor() in components factored directly
  /// (MultigridOptions::direct_component_size).
  Eigen::Index direct_unknowns() const;
  /// The CHOLMOD solver of those components (nullptr without any). It is
  /// kept across factor() calls and re-analyses only when their pattern
  /// changes.
  const LinearSolver* direct_solver() const;
  /// Σ nnz(A_l) / nnz(A_0) of the last factor().
  double operator_complexity() const;
  /// Bytes held by the factored hierarchy (matrices, prolongations, work
  /// vectors, coarsest factor; for directly factored components their
  /// lower triangle, which CHOLMOD's solver also holds with its factor,
  /// neither counted). Of the multigrid part this is all the solver keeps
  /// of A: its finest level (renumbered) also serves the frame's residuals,
  /// so no separate copy of A's lower triangle is held.
  std::size_t memory_bytes() const;
  /// Wall-clock seconds of the last factor() (hierarchy + Galerkin + smoother
  /// setup + coarsest factorization).
  double setup_seconds() const { return setup_seconds_; }
  /// Relative residual ‖b − A x‖/‖b‖ after each cycle (multigrid) or CG
  /// iteration (mg-pcg, recurrence residual), one vector per column of the
  /// last solve().
  const std::vector<std::vector<double>>& residual_history() const { return history_; }

 private:
  void analyze_lower(const SpMat& lower) override;
  void factor_lower(const SpMat& lower) override;
  void factor_lower_owned(SpMat&& lower) override;
  /// The hierarchy of the full symmetric A (renumbered when reordering);
  /// takes A's storage (A is left empty).
  void factor_full(SpMat& A);
  /// Full A from its lower triangle, renumbered breadth-first when
  /// MultigridOptions::reorder (the order is kept for the solves).
  SpMat full_matrix(const SpMat& lower);
  Eigen::MatrixXd solve_factored(const Eigen::MatrixXd& B) override;
  bool is_direct() const override { return false; }
  bool keeps_matrix() const override { return true; }
  Eigen::MatrixXd own_residual(const Eigen::MatrixXd& B, const Eigen::MatrixXd& X) const override;

  struct Impl;
  MultigridOptions mg_;
  std::optional<MultigridHierarchy> geometric_;
  Eigen::MatrixXd near_null_;
  std::unique_ptr<Impl> impl_;
  std::vector<std::vector<double>> history_;
  double setup_seconds_ = 0.0;
};

/// Options for fourth-order systems with a near-null space (the
/// bi-Laplacian of the thin-plate fill): aggregation strength 0.05 (larger
/// aggregates, so fewer coarse unknowns and less memory) and the K-cycle,
/// whose iteration count stays flat with the problem size where the
/// V-cycle's grows (docs/multigrid.md).
MultigridOptions fourth_order_multigrid_options(bool pcg = true);

/// Polynomial near-null space of a surface's unknowns: columns 1, x, y, z
/// (degree 1) and, for degree 2, the six monomials x², y², z², xy, xz, yz
/// — of the points centred at their mean and scaled by their largest extent
/// (n × 4 or n × 10). For fourth-order systems such as the bi-Laplacian of
/// the thin-plate fill. Throws SolverError for degree outside {1, 2} or
/// non-finite points.
Eigen::MatrixXd polynomial_near_null(const Eigen::MatrixXd& points, int degree = 1);

/// Hands a near-null space to `solver` when it is an algebraic
/// MultigridSolver (returns true); any other backend ignores it (false).
/// Lets a stage that knows its geometry improve multigrid without knowing
/// which backend the user named.
bool set_near_null_space(LinearSolver& solver, const Eigen::MatrixXd& near_null);
/// True when set_near_null_space would hand the space to `solver` (so a
/// caller builds it only then).
bool uses_near_null_space(const LinearSolver& solver);

}  // namespace blend::solvers
