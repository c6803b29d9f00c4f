#pragma once
// Internal to solvers/multigrid/: the factored state of a MultigridSolver —
// its levels, the coarsest factor, the directly factored components, the
// renumbering — and the cycle that runs on it (cycle.cpp). multigrid.cpp
// builds it, solve.cpp iterates with it. Not installed API.
#include <Eigen/SparseCholesky>
#include <memory>

#include "solvers/multigrid/detail_sparse.h"
#include "solvers/multigrid/multigrid.h"

namespace blend::solvers {

namespace mg_detail {
/// Columns solved together (blocks of B are cut to this width).
inline constexpr int kMaxBlock = 4;
}  // namespace mg_detail

struct MultigridSolver::Impl {
  using Index = mg_detail::Index;
  using RowSpMat = mg_detail::RowSpMat;
  /// A block of right-hand sides / iterates: n × k, row-major, so that one
  /// pass over a sparse row serves all k columns.
  using Block = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  static constexpr int kMaxBlock = mg_detail::kMaxBlock;

  struct Level {
    SpMat A;  ///< full symmetric: column j is row j
    Eigen::VectorXd inv_diag;
    double lmax = 1.0;
    SpMat P;     ///< to the next coarser level; columns = rows of Pᵀ
    RowSpMat Pr; ///< the same, row-major (rows of P)
    /// Implicit prolongation P = T − ω D⁻¹ A T (near-null aggregation): only
    /// the tentative T is kept (both layouts); P and Pr are then empty.
    bool implicit = false;
    double omega = 0.0;
    SpMat T;
    RowSpMat Tr;
    Block x, b, r, d, xn;
    /// K-cycle work blocks (saved right-hand side, the two Krylov
    /// directions' images under A, the first direction); empty otherwise.
    Block kb, kc, kv, kw;
    /// Threads of this level's kernels (1 below parallel_min_rows).
    int threads = 1;
  };

  std::vector<Level> levels;
  /// Breadth-first renumbering of the finest level (new = order(old));
  /// empty when MultigridOptions::reorder is off.
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> order;
  Eigen::SimplicialLLT<SpMat, Eigen::Lower> coarse;
  Index coarse_nnz = 0;
  /// Components factored directly (MultigridOptions::direct_component_size):
  /// the last n_direct unknowns of the renumbering, their lower triangle
  /// (for the residuals) and their CHOLMOD factor (kept across factor() calls,
  /// so a repeated pattern reuses its analysis).
  Index n_direct = 0;
  SpMat direct_A;
  std::unique_ptr<LinearSolver> direct;
  double chebyshev_ratio = 30.0;
  int smoothing_steps = 2;
  MultigridCycle cycle_kind = MultigridCycle::V;

  /// Unknowns of the multigrid part (the finest level; 0 without one).
  Index mg_rows() const { return levels.empty() ? 0 : levels.front().A.rows(); }

  /// A caller's column v in the solver's numbering, cut into the multigrid
  /// part (mg, mg_rows()) and the direct part (direct, n_direct); a null
  /// part is skipped.
  template <class Column>
  void gather(const Column& v, Eigen::VectorXd* mg, Eigen::VectorXd* direct) const {
    const Index n_mg = mg_rows();
    if (mg) mg->resize(n_mg);
    if (direct) direct->resize(n_direct);
    if (order.size() == 0) {  // no renumbering, so no direct part
      if (mg) *mg = v;
      return;
    }
    const int* nw = order.indices().data();
    for (Index i = 0; i < v.size(); ++i) {
      const Index j = nw[i];
      if (j < n_mg) {
        if (mg) (*mg)[j] = v[i];
      } else if (direct) {
        (*direct)[j - n_mg] = v[i];
      }
    }
  }
  /// The inverse of gather: the caller's column v from the multigrid part
  /// (mg[j · mg_stride], a column of a row-major block or a vector) and the
  /// direct part; the rows of a null part are left as they are.
  template <class Column>
  void scatter(const double* mg, Index mg_stride, const double* direct, Column&& v) const {
    const Index n_mg = mg_rows();
    if (order.size() == 0) {
      if (mg)
        for (Index i = 0; i < v.size(); ++i) v[i] = mg[i * mg_stride];
      return;
    }
    const int* nw = order.indices().data();
    for (Index i = 0; i < v.size(); ++i) {
      const Index j = nw[i];
      if (j < n_mg) {
        if (mg) v[i] = mg[j * mg_stride];
      } else if (direct) {
        v[i] = direct[j - n_mg];
      }
    }
  }

  // The cycle and its kernels (cycle.cpp).

  /// An n × k zero block whose pages are advised huge before they are
  /// first written (mg_detail::advise_huge_pages; large blocks only).
  static Block zero_block(Index n, Index k);
  /// Sizes every level's work blocks for k columns (and the K-cycle's on
  /// the levels between the finest and the coarsest; empty elsewhere).
  void set_width(int k);
  /// R = B − A X on level L.
  void residual(Level& L, const Block& X, const Block& B, Block& R);
  /// r −= A x on the finest level for one column, x[i] = xp[i · stride]
  /// (a column of a row-major block, or a vector for stride 1); O(n) memory.
  void subtract_finest_product(const double* xp, Index stride, Eigen::VectorXd& r);
  /// Y = A X on level L.
  void apply(Level& L, const Block& X, Block& Y);
  /// Chebyshev smoothing of A X = B on level L (X in L.x; zero_initial: X = 0).
  void smooth(Level& L, bool zero_initial);
  /// One cycle on level l for A X = B (L.b), improving L.x: smooth,
  /// restrict the residual, coarse correction, prolongate, smooth.
  void cycle(std::size_t l, bool zero_initial);
  /// C.b = Pᵀ L.r (the residual restricted to the next coarser level C).
  void restrict_residual(Level& L, Level& C);
  /// L.x += P C.x (the coarse correction prolongated to level L).
  void prolongate_correction(Level& L, const Level& C);
  /// Approximate solve of A_c X = B on level c (B in C.b, X into C.x): one
  /// cycle (V), two (W), or two steps of a Krylov method preconditioned by
  /// the cycle (K); the coarsest level is solved exactly.
  void coarse_correction(std::size_t c);
  /// Per-column dot products of two n × k blocks, summed serially in row
  /// order (deterministic).
  static void column_dots(const Block& A, const Block& B, double* out);
};

}  // namespace blend::solvers
