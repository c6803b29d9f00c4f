#pragma once
// One runtime interface for sparse symmetric positive-definite systems
// A X = B, with backends chosen by name:
//
//   "cholmod"  SuiteSparse CHOLMOD supernodal Cholesky (default; fastest
//              above ~50k unknowns)
//   "ldlt"     Eigen SimplicialLDLT (fastest on small systems)
//   "cg"       Eigen conjugate gradients, incomplete-Cholesky preconditioner;
//              reports iterations and residual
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
// Errors: a matrix that is not square, not SPD (factorization failure) or a
// right-hand side of the wrong size throws SolverError. Iterative
// non-convergence does not throw: it is reported in last_report().
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <memory>
#include <string>
#include <vector>

#include "solvers/solver_error.h"

namespace blend::solvers {

using SpMat = Eigen::SparseMatrix<double>;

/// Options shared by the backends (iterative ones read the tolerances).
struct LinearSolverOptions {
  double tolerance = 1e-10;  ///< relative residual ‖AX−B‖/‖B‖ target (cg)
  int max_iterations = 0;    ///< 0: 2·n for cg
};

/// What the last solve did. Direct backends report iterations = 1 and the
/// residual they achieved (computed, not assumed).
struct SolveReport {
  bool converged = true;
  int iterations = 0;
  double relative_residual = 0.0;  ///< max over the right-hand-side columns
};

class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  /// Backend name ("cholmod", "ldlt", "cg").
  virtual std::string name() const = 0;
  /// Symbolic analysis of A's sparsity pattern (lower or full storage; only
  /// the lower triangle is read by the direct backends).
  virtual void analyze(const SpMat& A) = 0;
  /// Numeric factorization; A must have the pattern given to analyze().
  /// Throws SolverError if A is not positive definite.
  virtual void factor(const SpMat& A) = 0;
  /// analyze() + factor().
  void compute(const SpMat& A) {
    analyze(A);
    factor(A);
  }
  /// Solves A X = B for an n×k block B. Throws SolverError before factor().
  virtual Eigen::MatrixXd solve(const Eigen::MatrixXd& B) = 0;
  /// Report of the last solve().
  const SolveReport& last_report() const { return report_; }
  /// Unknowns of the factored system (0 before analyze()).
  Eigen::Index size() const { return n_; }

 protected:
  SolveReport report_;
  Eigen::Index n_ = 0;
};

/// Creates a backend by name. Throws SolverError for an unknown name, listing
/// the known ones.
std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name,
                                                 const LinearSolverOptions& options = {});

/// Names accepted by make_linear_solver, in a stable order.
std::vector<std::string> linear_solver_names();

}  // namespace blend::solvers
