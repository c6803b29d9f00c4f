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
//
// Q is read through its lower triangle only (like LinearSolver), so full or
// lower-only storage both work. precompute() splits Q in one pass over its
// nonzeros, O(nnz(Q) + n), then analyses and factors Q_ff (m×m, m = free
// count) with the named backend; solve() costs one Q_fk product and one
// block solve, O(nnz(Q)·c + solve). Deterministic.
//
// Edge cases: no free unknowns (everything fixed) -> solve() returns Y
// scattered; no known unknowns -> a plain solve of Q x = −b (Q must be SPD).
//
// Errors (SolverError, message prefixed "FixedQuadratic: "): Q not square or
// with non-finite entries; known indices out of range or repeated; unknown
// backend; Q_ff not positive definite (the message says the free block is
// singular, e.g. a connected component with no fixed vertex, and quotes the
// backend's error; the "cg" backend detects this only through a
// non-positive diagonal, otherwise it shows as non-convergence in
// last_report()); solve() before a successful precompute(); Y not |known|×c;
// B neither empty nor n×c; non-finite Y or B. A failed precompute() leaves
// the object not ready().
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <string>
#include <vector>

#include "solvers/linear/linear_solver.h"

namespace blend::solvers {

class FixedQuadratic {
 public:
  /// Factors Q_ff. `known` are row/column indices of Q, unique, in range
  /// (else SolverError), in any order: row k of Y is the value of known[k].
  /// `backend` is a make_linear_solver name, `options` go to it.
  void precompute(const SpMat& Q, const std::vector<int>& known,
                  const std::string& backend = "cholmod",
                  const LinearSolverOptions& options = {});
  /// Full solution (n×c): known rows equal Y (|known|×c), free rows
  /// minimise the energy. B is n×c or empty (zero linear term). With no
  /// known indices Y may be 0×0 and then c = B.cols(). Reuses the
  /// factorization; any number of calls with new Y / B.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& Y, const Eigen::MatrixXd& B = {}) ;
  /// Report of the inner solver's last solve (default report before any).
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
