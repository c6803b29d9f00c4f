#pragma once
// One runtime interface for sparse symmetric positive-definite systems
// A X = B, with backends chosen by name:
//
//   "cholmod"  SuiteSparse CHOLMOD supernodal Cholesky (default; fastest
//              above ~50k unknowns)
//   "ldlt"     Eigen SimplicialLDLT (fastest on small systems)
//   "cg"       Eigen conjugate gradients, incomplete-Cholesky preconditioner;
//              reports iterations and residual
//   "cg-jacobi" the same with the diagonal (Jacobi) preconditioner: no
//              factorization at all; the choice for well-conditioned systems
//              such as a short implicit smoothing step (M − tL, t ~ h²)
//   "multigrid" stand-alone multigrid cycles, hierarchy by smoothed
//              aggregation from the matrix (solvers/multigrid/multigrid.h;
//              a geometric hierarchy from a mesh: libblend/core/hierarchy.h)
//   "mg-pcg"   conjugate gradients preconditioned by one multigrid cycle
//   (plus any name added with register_linear_solver; linear_solver_names()
//   lists them all)
//
// Usage: analyze the sparsity pattern once, factor (again whenever only the
// values change), then solve any number of right-hand-side blocks (n×k) at
// once.
//
//   auto s = make_linear_solver("cholmod");
//   s->compute(A);                  // analyze + factor
//   Eigen::MatrixXd X = s->solve(B); // B is n×k
//   s->factor(A2);                  // same pattern, new values: no re-analysis
//
// Contract shared by every backend:
//   * Only the lower triangle of A is read (upper entries are ignored), so A
//     may be stored in full or lower-only; it is treated as symmetric.
//   * Errors throw SolverError: A not square, non-finite entries in A or B,
//     a non-positive diagonal entry, factorization failure (not SPD; the
//     direct backends), solve() before a successful factor(), B with the
//     wrong number of rows, invalid options.
//   * Iterative non-convergence does not throw: it is reported in
//     last_report(). Direct backends report the residual they actually
//     achieved, after up to `max_refinement_steps` steps of iterative
//     refinement on columns whose residual exceeds `refinement_threshold`.
//   * A 0×0 system is valid: solve() of a 0×k block returns 0×k.
//   * Results are deterministic (cg starts from X = 0).
//
// Backends: solvers/linear/cholmod_solver.h, solvers/linear/ldlt_solver.h,
// solvers/linear/cg_solver.h, solvers/multigrid/multigrid.h (constructible directly
// as well as by name).
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "solvers/linear/solver_error.h"

namespace blend::solvers {

using SpMat = Eigen::SparseMatrix<double>;

/// Options shared by the backends (iterative ones read the tolerances).
/// Invalid values (tolerance not finite and > 0, negative counts, threshold
/// not finite and >= 0) make make_linear_solver / the constructors throw.
struct LinearSolverOptions {
  double tolerance = 1e-10;  ///< relative residual ‖AX−B‖/‖B‖ target (cg)
  int max_iterations = 0;    ///< 0: 2·n for cg
  /// Direct backends: columns whose relative residual exceeds this after the
  /// triangular solves get iterative refinement X += A⁻¹(B − AX).
  double refinement_threshold = 1e-6;
  /// Direct backends: at most this many refinement steps (0 disables).
  int max_refinement_steps = 2;
  /// The factor serves many solves of a few columns (the global step of a
  /// local-global iteration). CHOLMOD then turns its supernodal factor into
  /// a simplicial one after each factorization: the same numbers, but
  /// triangular solves of 1–4 columns without a BLAS call per supernode,
  /// which cost more than the arithmetic at so few columns. A later
  /// factorization analyses the pattern again. Other backends ignore it.
  bool many_solves = false;
  /// Threads for independent work inside a backend ("cholmod": the blocks
  /// of a system that splits into connected components); 0: the hardware
  /// concurrency, at most 8 (solvers/common/parallel.h). Results do not
  /// depend on it.
  int num_threads = 0;
};

/// What the last solve did. Direct backends report iterations = 1 and the
/// residual they achieved (computed, not assumed).
struct SolveReport {
  bool converged = true;
  int iterations = 0;
  /// ‖AX−B‖/‖B‖ per column (‖AX−B‖ for a zero column), max over columns;
  /// computed with A, not estimated.
  double relative_residual = 0.0;
  /// Direct backends: iterative-refinement steps taken (0 when not needed).
  int refinement_steps = 0;
};

class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  /// Backend name ("cholmod", "ldlt", "cg").
  virtual std::string name() const = 0;
  /// Symbolic analysis of A's sparsity pattern (lower or full storage; only
  /// the lower triangle is read). Invalidates any previous factorization.
  /// Throws SolverError if A is not square. O(nnz) plus the ordering.
  virtual void analyze(const SpMat& A) = 0;
  /// Numeric factorization, reusing the last analysis when A's lower-triangle
  /// pattern equals the analysed one (checked, O(nnz)); a different pattern,
  /// or no analyze() yet, triggers a fresh analysis first (analysis_count()
  /// tells). Throws SolverError if A is not positive definite (direct
  /// backends; cg only checks the diagonal) or has non-finite entries; after
  /// a throw the solver is not factored.
  virtual void factor(const SpMat& A) = 0;
  /// analyze() + factor().
  void compute(const SpMat& A) {
    analyze(A);
    factor(A);
  }
  /// Solves A X = B for an n×k block B, all columns at once. Throws
  /// SolverError before a successful factor(), if B.rows() != size() or B
  /// has non-finite entries. Updates last_report().
  virtual Eigen::MatrixXd solve(const Eigen::MatrixXd& B) = 0;
  /// Report of the last solve().
  const SolveReport& last_report() const { return report_; }
  /// Unknowns of the factored system (0 before analyze()).
  Eigen::Index size() const { return n_; }
  /// Symbolic analyses performed so far (explicit or triggered by factor()
  /// with a new pattern); lets callers verify that refactoring reused one.
  int analysis_count() const { return analyses_; }

 protected:
  SolveReport report_;
  Eigen::Index n_ = 0;
  int analyses_ = 0;
};

/// What the registry records about a backend.
struct LinearSolverInfo {
  std::string description;  ///< one line, for --help and reports
  /// Direct (factorization) backend: solve() is exact up to round-off and
  /// factor() throws for a matrix that is not positive definite. Iterative
  /// backends report non-convergence instead.
  bool direct = false;
};

/// Creates a solver from options (a registered backend).
using LinearSolverFactory =
    std::function<std::unique_ptr<LinearSolver>(const LinearSolverOptions&)>;

/// Creates a backend by name (one of linear_solver_names()). Throws
/// SolverError for an unknown name, listing the known ones, for invalid
/// options, or when a registered factory returns no solver.
std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name,
                                                 const LinearSolverOptions& options = {});

/// Every name make_linear_solver accepts, in registration order: the
/// built-ins ("cholmod", "ldlt", "cg", "cg-jacobi", "multigrid", "mg-pcg"),
/// then the names added with register_linear_solver.
std::vector<std::string> linear_solver_names();

/// True when `name` is registered.
bool has_linear_solver(const std::string& name);

/// The registry's record of `name`; throws SolverError (listing the known
/// names) when it is not registered.
LinearSolverInfo linear_solver_info(const std::string& name);

/// Makes `factory` available to make_linear_solver — and so to every stage
/// and every subcommand that takes a backend name — under `name`. The
/// built-ins are registered through this same function. Registering a
/// user name again replaces its factory (returns false; true for a new
/// name). Throws SolverError for an empty name, a built-in name or an empty
/// factory. Thread-safe; the factory is copied and called under no lock.
///
/// From a static library, call the registration from code the program
/// runs (e.g. a register_my_solvers() called in main): a linker drops an
/// object file that nothing references, static initializers included.
bool register_linear_solver(const std::string& name, LinearSolverFactory factory,
                            LinearSolverInfo info = {});

/// Removes a user-registered name; returns false when it was not registered.
/// Throws SolverError for a built-in name.
bool unregister_linear_solver(const std::string& name);

}  // namespace blend::solvers
