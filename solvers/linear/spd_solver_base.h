#pragma once
// The frame shared by the LinearSolver backends. It owns everything that is
// not backend-specific, so every backend behaves identically at the edges:
//
//   * validation (square A, finite values, positive diagonal, RHS rows,
//     finite B, solve() only after a successful factor(), options);
//   * extraction of A's lower triangle (the only part any backend reads);
//   * the pattern check that lets factor() reuse the symbolic analysis and
//     re-analyse only when the lower-triangle pattern changed;
//   * the 0×0 system;
//   * the true residual ‖AX−B‖/‖B‖ in last_report() and, for direct
//     backends, iterative refinement of columns with a poor residual.
//
// A backend implements the four hooks below (and may opt into keeping A
// itself, keeps_matrix); they only ever see validated,
// non-empty (n >= 1) input. Not thread-safe: one solver object per thread.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstdint>
#include <string>

#include "solvers/linear/linear_solver.h"

namespace blend::solvers {

class SpdSolverBase : public LinearSolver {
 public:
  /// See LinearSolver::analyze. O(nnz) + the backend's ordering.
  void analyze(const SpMat& A) final;
  /// See LinearSolver::factor. O(nnz) checks + the backend's numeric work.
  void factor(const SpMat& A) final;
  /// See LinearSolver::solve. Direct backends: O(nnz(L)·k) per solve plus
  /// O(nnz(A)·k) for the residual, times (1 + refinement steps).
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) final;

  /// True after a factor() that did not throw (and no analyze() since).
  bool factored() const { return factored_; }
  const LinearSolverOptions& options() const { return options_; }

 protected:
  /// Throws SolverError for invalid options (see LinearSolverOptions).
  explicit SpdSolverBase(const LinearSolverOptions& options);

  /// Symbolic analysis of `lower` (n×n, n >= 1, lower triangle, compressed,
  /// sorted). Invalidates any numeric factorization.
  virtual void analyze_lower(const SpMat& lower) = 0;
  /// Numeric factorization of `lower`, whose pattern is the one last given
  /// to analyze_lower(). Throws SolverError when it fails. `lower` stays
  /// alive and unchanged until the next analyze()/factor().
  virtual void factor_lower(const SpMat& lower) = 0;
  /// Solves with the current factorization; B is n×k, n, k >= 1, finite.
  /// Iterative backends set report_.converged and report_.iterations.
  virtual Eigen::MatrixXd solve_factored(const Eigen::MatrixXd& B) = 0;
  /// Direct backends (true) get iterations = 1, converged = true and
  /// iterative refinement from the frame.
  virtual bool is_direct() const = 0;

  /// Optional. Backends that keep their own copy of A (an iterative
  /// backend's, possibly renumbered) return true and implement
  /// own_residual(). The frame then hands them the lower triangle
  /// (factor_lower_owned) and keeps none itself. It recognises a repeated
  /// pattern by a fingerprint (size, nonzeros and a 64-bit hash of the
  /// index arrays) and asks the backend for residuals. Such a backend's
  /// analyze_lower() must not keep anything that a later factor relies on,
  /// since a hash collision would skip it.
  virtual bool keeps_matrix() const { return false; }
  /// factor_lower() for a backend that keeps_matrix(), called instead of it:
  /// `lower` is the backend's to free as soon as it has its own copy (the
  /// frame holds no other). By default forwards to factor_lower().
  virtual void factor_lower_owned(SpMat&& lower) { factor_lower(lower); }
  /// B − A X with the backend's own A (called only when keeps_matrix()).
  virtual Eigen::MatrixXd own_residual(const Eigen::MatrixXd& B, const Eigen::MatrixXd& X) const;

  /// "<name>: <what>" as a SolverError, for uniform messages.
  [[noreturn]] void fail(const std::string& what) const;

 private:
  Eigen::MatrixXd residual(const Eigen::MatrixXd& B, const Eigen::MatrixXd& X) const;
  void refine(const Eigen::MatrixXd& B, Eigen::MatrixXd& X, Eigen::VectorXd& res);

  LinearSolverOptions options_;
  /// Whether A's pattern matches the last analysed one.
  bool same_pattern_as_analysed(const SpMat& L) const;

  SpMat lower_;  ///< lower triangle of the last analysed / factored matrix
                 ///< (empty after factor() when the backend keeps_matrix())
  std::uint64_t pattern_hash_ = 0;  ///< fingerprint of lower_'s pattern
  Eigen::Index pattern_nnz_ = -1;
  bool analyzed_ = false;
  bool factored_ = false;
};

}  // namespace blend::solvers
