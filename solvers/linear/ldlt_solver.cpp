#include "solvers/linear/ldlt_solver.h"

#include <cmath>
#include <sstream>

namespace blend::solvers {

LdltSolver::LdltSolver(const LinearSolverOptions& options) : SpdSolverBase(options) {}

void LdltSolver::analyze_lower(const SpMat& lower) {
  ldlt_.analyzePattern(lower);
  if (ldlt_.info() != Eigen::Success) fail("symbolic analysis failed");
}

void LdltSolver::factor_lower(const SpMat& lower) {
  ldlt_.factorize(lower);
  if (ldlt_.info() != Eigen::Success) {
    fail("matrix is not positive definite (zero pivot in SimplicialLDLT)");
  }
  const Eigen::VectorXd d = ldlt_.vectorD();
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    if (!(d[i] > 0.0) || !std::isfinite(d[i])) {
      std::ostringstream os;
      os << "matrix is not positive definite (pivot D(" << i << ") = " << d[i] << " is not positive and finite, at step "
         << i << " of " << d.size() << " in the fill-reducing order)";
      fail(os.str());
    }
  }
}

Eigen::MatrixXd LdltSolver::solve_factored(const Eigen::MatrixXd& B) {
  Eigen::MatrixXd X = ldlt_.solve(B);
  return X;
}

}  // namespace blend::solvers
