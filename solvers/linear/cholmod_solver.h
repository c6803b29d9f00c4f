#pragma once
// "cholmod" backend: SuiteSparse CHOLMOD supernodal Cholesky A = L Lᵀ (with
// CHOLMOD's fill-reducing ordering: AMD, METIS when AMD fills badly).
//
//   analyze()  symbolic analysis only (ordering + supernodal structure);
//              this dominates the cost at large sizes, so
//   factor()   reuses it whenever the lower-triangle pattern is unchanged
//              and only redoes the numeric factorization.
//   solve()    forward/back substitution for all k columns at once,
//              O(nnz(L)·k), then the residual check / refinement of
//              SpdSolverBase.
//
// Independent blocks: when A's graph falls apart into connected components
// (separate features of a patch), each component of at least 4096 unknowns
// gets a factor of its own and the smaller ones share one. The blocks are
// analysed, factored and solved in parallel (LinearSolverOptions::
// num_threads). The split depends on A's pattern alone, so the result does
// not depend on the thread count.
//
// Throws SolverError (besides the shared checks of linear_solver.h):
//   "cholmod: matrix is not positive definite (CHOLMOD status 1 ...)" when
//   the numeric factorization meets a non-positive pivot; other CHOLMOD
//   failures (out of memory, problem too large for 32-bit indices) name the
//   CHOLMOD status. Uses 32-bit CHOLMOD indices (Eigen's SpMat indices).
//
// CHOLMOD's headers are private to blend_solvers: the state lives behind a
// pointer. Neither copyable nor movable (hold it by std::unique_ptr). Not thread-safe (one object per thread).
#include <memory>

#include "solvers/linear/spd_solver_base.h"

namespace blend::solvers {

class CholmodSolver final : public SpdSolverBase {
 public:
  explicit CholmodSolver(const LinearSolverOptions& options = {});
  ~CholmodSolver() override;
  CholmodSolver(const CholmodSolver&) = delete;
  CholmodSolver& operator=(const CholmodSolver&) = delete;

  std::string name() const override { return "cholmod"; }
  /// Independent blocks of the analysed system (1 when it does not split,
  /// 0 before analyze()).
  int block_count() const;

 private:
  void analyze_lower(const SpMat& lower) override;
  void factor_lower(const SpMat& lower) override;
  Eigen::MatrixXd solve_factored(const Eigen::MatrixXd& B) override;
  bool is_direct() const override { return true; }

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace blend::solvers
