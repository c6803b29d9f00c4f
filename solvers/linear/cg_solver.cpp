#include "solvers/linear/cg_solver.h"

#include <algorithm>

namespace blend::solvers {

CgSolver::CgSolver(const LinearSolverOptions& options, CgPreconditioner preconditioner)
    : SpdSolverBase(options), preconditioner_(preconditioner) {
  ic_cg_.setTolerance(options.tolerance);
  diag_cg_.setTolerance(options.tolerance);
  if (options.max_iterations > 0) {
    ic_cg_.setMaxIterations(options.max_iterations);
    diag_cg_.setMaxIterations(options.max_iterations);
  }  // else Eigen's default, 2n
}

void CgSolver::analyze_lower(const SpMat& lower) {
  full_ = lower.selfadjointView<Eigen::Lower>();
  if (preconditioner_ == CgPreconditioner::IncompleteCholesky) ic_cg_.analyzePattern(full_);
  use_ic_ = false;
}

void CgSolver::factor_lower(const SpMat& lower) {
  full_ = lower.selfadjointView<Eigen::Lower>();  // same pattern, new values
  use_ic_ = false;
  if (preconditioner_ == CgPreconditioner::IncompleteCholesky) {
    ic_cg_.factorize(full_);
    use_ic_ = ic_cg_.info() == Eigen::Success;
  }
  if (!use_ic_) diag_cg_.compute(full_);
}

template <class Cg>
Eigen::MatrixXd CgSolver::run(const Cg& cg, const Eigen::MatrixXd& B) {
  Eigen::MatrixXd X(B.rows(), B.cols());
  report_.converged = true;
  report_.iterations = 0;
  for (Eigen::Index j = 0; j < B.cols(); ++j) {
    X.col(j) = cg.solve(B.col(j));  // zero initial guess
    report_.converged = report_.converged && cg.info() == Eigen::Success;
    report_.iterations = std::max(report_.iterations, static_cast<int>(cg.iterations()));
  }
  return X;
}

Eigen::MatrixXd CgSolver::solve_factored(const Eigen::MatrixXd& B) {
  return use_ic_ ? run(ic_cg_, B) : run(diag_cg_, B);
}

}  // namespace blend::solvers
