#pragma once
// Split (mixed) multigrid for the constrained bi-Laplacian of the thin-plate
// fill: Q_ff x = b with Q = L M⁻¹ L, L the cotangent
// Laplacian (negative semi-definite), M the lumped mass, f the free
// unknowns.
//
// Multigrid applied to Q_ff directly with the constant as its only
// near-null vector (mg-pcg with a geometric or algebraic hierarchy)
// converges, but slowly and mesh-dependently: the system is fourth order and
// the prolongation linear (m_P + m_R = 4 = 2m, below the classical
// requirement). This solver instead runs flexible CG on Q_ff preconditioned by
//
//     Z = K⁻¹ M_f K⁻¹,   K = −L_ff  (the constrained Laplacian, SPD),
//
// i.e. two second-order solves with a mass scaling between them: since
// Q_ff = K M_f⁻¹ K + L_fk M_k⁻¹ L_kf, the preconditioned operator is the
// identity plus a positive semi-definite term of rank ≤ the number of fixed
// vertices adjacent to free ones, whose spectrum clusters well in practice;
// κ(Z Q_ff) grows like 1/h, which set_boundary() removes. Each K⁻¹
// is an inner "mg-pcg" solve to `inner_tolerance` — geometric on a
// restricted hierarchy when given, else algebraic — and the outer CG uses
// the Polak–Ribière β, which tolerates the slightly variable
// preconditioner, and replaces its recurrence residual by the true one
// every `residual_replacement` iterations.
//
// set_boundary(L_fk, M_k) adds a coarse boundary correction (Woodbury on
// aggregates of the fixed vertices next to free ones) that removes the
// smooth part of the boundary term: the outer count is then flat under
// refinement, where without it it grows (docs/multigrid.md).
//
// The solver reads Q (the matrix given to factor()) only for products; K and
// M_f are fixed at construction, so factor() of a new Q with the same free
// set reuses the inner hierarchy (built in the first factor()). Q must be
// the bi-Laplacian of the same free set for the fast convergence; any SPD Q
// is solved correctly, only slower.
//
// Reporting as every iterative backend: iterations = outer iterations (max
// over columns), converged only when the true residual met the tolerance;
// inner_iterations() totals the inner PCG iterations of the last solve().
// Errors (SolverError, "mg-split: ..."): K not square or not matching M_f,
// M_f not finite and positive, a system whose size differs from K's.
#include <Eigen/Cholesky>
#include <memory>
#include <optional>

#include "solvers/multigrid/multigrid.h"

namespace blend::solvers {

struct SplitBiLaplacianOptions {
  /// Relative residual of each inner K⁻¹ solve (finite, in (0, 1)). A
  /// looser inner solve is cheaper per outer iteration but makes the
  /// preconditioner vary more, so the outer count rises; 1e-7 balances the
  /// two on the thin-plate systems (docs/multigrid.md).
  double inner_tolerance = 1e-7;
  /// Options of the inner multigrid (its pcg flag is forced on).
  MultigridOptions inner{};
  /// Outer iterations when LinearSolverOptions::max_iterations is 0.
  int default_max_iterations = 500;
  /// Every this many outer iterations the recurrence residual is replaced
  /// by the true one, b − Q x (one product with Q; 0: only when the
  /// recurrence meets the tolerance). On ill-conditioned systems (κ(Q_ff)
  /// near 1e16 on fine meshes) the recurrence drifts off the true residual,
  /// and the check at the tolerance then restarts the iteration far from
  /// it, which can cost several times the outer iterations. Must be >= 0.
  int residual_replacement = 5;
  /// Boundary correction (set_boundary): fixed boundary vertices per
  /// aggregate of the coarse boundary space (>= 1).
  int boundary_aggregate = 8;
  /// At most this many coarse boundary functions (aggregates grow beyond
  /// boundary_aggregate to stay below it); each costs two inner solves in
  /// the first factor() and 8 bytes per free unknown (>= 1).
  int max_boundary_columns = 64;
};

class SplitBiLaplacianSolver final : public SpdSolverBase {
 public:
  /// K = −L_ff (m×m SPD, full or lower storage), mass_free = diagonal of
  /// M_f (m, > 0), hierarchy: for K's unknowns (e.g. restrict_hierarchy of a
  /// mesh hierarchy to the free vertices) or std::nullopt for aggregation.
  SplitBiLaplacianSolver(const LinearSolverOptions& options, SpMat K,
                         Eigen::VectorXd mass_free,
                         std::optional<MultigridHierarchy> hierarchy = std::nullopt,
                         const SplitBiLaplacianOptions& split = {});
  ~SplitBiLaplacianSolver() override;
  SplitBiLaplacianSolver(const SplitBiLaplacianSolver&) = delete;
  SplitBiLaplacianSolver& operator=(const SplitBiLaplacianSolver&) = delete;

  std::string name() const override { return "mg-split"; }

  /// Boundary correction. Q_ff = K M_f⁻¹ K + L_fk M_k⁻¹ L_kf: the second
  /// term, which Z = K⁻¹ M_f K⁻¹ misses, makes κ(Z Q_ff) grow like 1/h,
  /// so the outer count grows under refinement. Given L_fk (free rows ×
  /// fixed columns, the Laplacian's coupling; columns without entries are
  /// ignored) and the fixed vertices' masses M_k, the fixed vertices next to free ones are grouped into aggregates
  /// of boundary_aggregate neighbours (along the boundary: two share a free
  /// neighbour), P their indicator vectors, and the preconditioner becomes
  /// the exact inverse of Z⁻¹ + L_fk P (Pᵀ M_k P)⁻¹ Pᵀ L_kf (Woodbury):
  ///     Ẑ r = Z r − W H⁻¹ Wᵀ r,  W = Z L_fk P,  H = Pᵀ L_kf W + Pᵀ M_k P.
  /// That is SPD and between Z⁻¹ and Q_ff, so the smooth part of the
  /// boundary term is resolved and the outer count stays flat under
  /// refinement. W is computed in
  /// the first factor() after this call: 2 × columns inner solves, and W is
  /// kept (columns × 8 bytes per free unknown). Throws SolverError when the
  /// sizes disagree with K or a mass is not finite and positive.
  void set_boundary(const SpMat& L_fk, const Eigen::VectorXd& mass_fixed);
  /// Coarse boundary functions of the correction (0 without one).
  Eigen::Index boundary_columns() const { return W_.cols(); }
  /// Inner mg-pcg iterations summed over the last solve().
  long long inner_iterations() const { return inner_iterations_; }
  /// The inner Laplacian solver (nullptr before the first factor()).
  const MultigridSolver* inner() const { return inner_.get(); }
  /// Relative residual after each outer iteration, per column.
  const std::vector<std::vector<double>>& residual_history() const { return history_; }

 private:
  void analyze_lower(const SpMat& lower) override;
  void factor_lower(const SpMat& lower) override;
  Eigen::MatrixXd solve_factored(const Eigen::MatrixXd& B) override;
  bool is_direct() const override { return false; }
  bool keeps_matrix() const override { return true; }  // Q_
  Eigen::MatrixXd own_residual(const Eigen::MatrixXd& B, const Eigen::MatrixXd& X) const override {
    Eigen::MatrixXd R = B;
    R.noalias() -= Q_ * X;
    return R;
  }

  SpMat K_;
  Eigen::VectorXd mass_;
  std::optional<MultigridHierarchy> hierarchy_;
  SplitBiLaplacianOptions split_;
  std::unique_ptr<MultigridSolver> inner_;
  /// Z r (two inner solves), then the boundary correction when set.
  Eigen::VectorXd precondition(const Eigen::VectorXd& r);
  /// W and H's factor from the boundary coupling (first factor() after
  /// set_boundary).
  void build_boundary();

  SpMat Q_;
  SpMat boundary_coupling_;         ///< L_fk P (free rows × aggregates)
  Eigen::VectorXd boundary_mass_;   ///< Pᵀ M_k P (diagonal: aggregate masses)
  Eigen::MatrixXd W_;               ///< Z L_fk P
  Eigen::LLT<Eigen::MatrixXd> H_;   ///< H = Pᵀ L_kf W + Pᵀ M_k P
  bool boundary_pending_ = false;
  long long inner_iterations_ = 0;
  std::vector<std::vector<double>> history_;
};

}  // namespace blend::solvers
