#pragma once
// Quadratic minimisation with fixed values:
//
//   minimise ½ xᵀ Q x + xᵀ b   subject to x_k = y_k for k in known
//
// Q is symmetric positive semi-definite, n×n; with the known unknowns
// eliminated the free block Q_ff must be positive definite. The free block is
// factored once in precompute(); solve() accepts any new fixed values y and
// linear terms b (n×c blocks, c columns solved at once) without refactoring.
//   x_f = Q_ff⁻¹ (−b_f − Q_fk y)
//
// (In the spirit of libigl's min_quad_with_fixed; written for this project.)
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <memory>
#include <string>
#include <vector>

#include "solvers/linear_solver.h"

namespace blend::solvers {

class FixedQuadratic {
 public:
  /// Factors Q_ff. `known` are row/column indices of Q, unique, in range
  /// (else SolverError). `backend` is a make_linear_solver name.
  void precompute(const SpMat& Q, const std::vector<int>& known,
                  const std::string& backend = "cholmod",
                  const LinearSolverOptions& options = {});
  /// Full solution (n×c): known rows equal Y (|known|×c), free rows
  /// minimise the energy. B is n×c or empty (zero linear term).
  Eigen::MatrixXd solve(const Eigen::MatrixXd& Y, const Eigen::MatrixXd& B = {}) ;
  /// Report of the inner solver's last solve.
  const SolveReport& last_report() const;
  const std::vector<int>& known() const { return known_; }
  const std::vector<int>& free() const { return free_; }
  bool ready() const { return solver_ != nullptr; }

 private:
  Eigen::Index n_ = 0;
  std::vector<int> known_, free_;
  SpMat Qfk_;
  std::unique_ptr<LinearSolver> solver_;
};

}  // namespace blend::solvers
