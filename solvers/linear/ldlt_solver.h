#pragma once
// "ldlt" backend: Eigen::SimplicialLDLT (A = P⁻¹ L D Lᵀ P, AMD ordering),
// fastest on small systems (no supernodes, no BLAS).
//
//   analyze()  analyzePattern: ordering + elimination tree.
//   factor()   factorize, reusing the analysis while the lower-triangle
//              pattern is unchanged. The LDLᵀ factorization itself exists
//              for indefinite matrices, so SPD is checked explicitly: every
//              pivot D(i) must be positive and finite.
//   solve()    O(nnz(L)·k) for k columns, then the shared residual check /
//              refinement.
//
// Throws SolverError (besides the shared checks of linear_solver.h):
//   "ldlt: matrix is not positive definite (zero pivot ...)" when Eigen
//   reports a numerical issue, "... (pivot D(i) = v is not positive and
//   finite ...)" otherwise.
#include <Eigen/SparseCholesky>

#include "solvers/linear/spd_solver_base.h"

namespace blend::solvers {

class LdltSolver final : public SpdSolverBase {
 public:
  explicit LdltSolver(const LinearSolverOptions& options = {});
  std::string name() const override { return "ldlt"; }

 private:
  void analyze_lower(const SpMat& lower) override;
  void factor_lower(const SpMat& lower) override;
  Eigen::MatrixXd solve_factored(const Eigen::MatrixXd& B) override;
  bool is_direct() const override { return true; }

  Eigen::SimplicialLDLT<SpMat, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt_;
};

}  // namespace blend::solvers
