#pragma once
// "cg" backend: Eigen conjugate gradients on the full symmetric matrix
// (rebuilt from A's lower triangle), preconditioned by incomplete Cholesky
// (Eigen::IncompleteCholesky, AMD ordering, with its automatic diagonal
// shift); if that fails, by the diagonal (Jacobi).
// "cg-jacobi" backend: the same class with the diagonal preconditioner from
// the start (no incomplete factorization: factor() is O(nnz)).
//
//   analyze()  symmetric expansion + the preconditioner's ordering.
//   factor()   the preconditioner's numeric factorization (reusing the
//              ordering while the pattern is unchanged).
//   solve()    every column from X = 0 (deterministic, no warm start), each
//              until ‖r‖ <= tolerance·‖b‖ (Eigen's recurrence residual) or
//              max_iterations (0: 2n). O(iterations·nnz) per column.
//
// last_report(): converged = every column met the tolerance; iterations =
// max over columns; relative_residual = max over columns of the true
// ‖AX−B‖/‖B‖ (recomputed, so it can differ slightly from Eigen's estimate).
// Non-convergence never throws. factor() only checks necessary conditions
// for SPD (finite, positive diagonal); an indefinite or singular matrix shows
// up as non-convergence.
#include <Eigen/IterativeLinearSolvers>

#include "solvers/linear/spd_solver_base.h"

namespace blend::solvers {

enum class CgPreconditioner {
  IncompleteCholesky,  ///< "cg" (falls back to Jacobi if the factorization fails)
  Jacobi,              ///< "cg-jacobi"
};

class CgSolver final : public SpdSolverBase {
 public:
  explicit CgSolver(const LinearSolverOptions& options = {},
                    CgPreconditioner preconditioner = CgPreconditioner::IncompleteCholesky);
  std::string name() const override {
    return preconditioner_ == CgPreconditioner::Jacobi ? "cg-jacobi" : "cg";
  }
  /// True when the last factor() got an incomplete-Cholesky preconditioner,
  /// false when it fell back to the diagonal one.
  bool uses_incomplete_cholesky() const { return use_ic_; }

 private:
  void analyze_lower(const SpMat& lower) override;
  void factor_lower(const SpMat& lower) override;
  Eigen::MatrixXd solve_factored(const Eigen::MatrixXd& B) override;
  bool is_direct() const override { return false; }

  template <class Cg>
  Eigen::MatrixXd run(const Cg& cg, const Eigen::MatrixXd& B);

  using IcCg = Eigen::ConjugateGradient<SpMat, Eigen::Lower | Eigen::Upper,
                                        Eigen::IncompleteCholesky<double, Eigen::Lower,
                                                                  Eigen::AMDOrdering<int>>>;
  using DiagCg = Eigen::ConjugateGradient<SpMat, Eigen::Lower | Eigen::Upper,
                                          Eigen::DiagonalPreconditioner<double>>;
  SpMat full_;  ///< symmetric matrix; the Eigen solvers keep a reference to it
  IcCg ic_cg_;
  DiagCg diag_cg_;
  bool use_ic_ = false;
  CgPreconditioner preconditioner_;
};

}  // namespace blend::solvers
