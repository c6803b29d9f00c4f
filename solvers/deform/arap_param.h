#pragma once
// As-rigid-as-possible parameterization of a triangulated disk into the
// plane (Liu, Zhang, Gotsman, Gortler 2008, "A local/global approach to mesh
// parameterization"), free boundary, kept locally injective by a
// flip-preventing line search (Smith & Schaefer 2015, "Bijective
// parameterization with free boundaries"). Mesh-agnostic: V (n×3) and F (m×3)
// in, UV (n×2) out. libblend/pipeline/parameterize.h is the Mesh-side entry point.
//
// Energy (per triangle t with area A_t, Jacobian J_t of the linear map from
// the triangle's own isometric 2-D frame to UV, best rotation R_t):
//
//   E(u) = Σ_t A_t ‖J_t − R_t‖²_F   /   Σ_t A_t        (reported normalised:
//                                                        0 ⇔ isometry)
//
// which equals ½ Σ_t Σ_{edges ij of t} cot θ_ij ‖(u_i − u_j) − R_t(x_i − x_j)‖²
// over the total area (θ_ij the angle opposite ij): the cotangent-weighted
// energy of Liu et al. It is non-negative for every non-degenerate triangle,
// obtuse ones included, because the cotangent form is the exact P1 stiffness.
//
// Algorithm
//   init     an injective start (see ArapInit): Tutte with uniform weights
//            and the boundary on a circle (the default: positive weights +
//            convex boundary ⇒ an embedding, Tutte 1963 / Floater 2003).
//   local    per triangle, R_t = the rotation closest to J_t (2×2 closed
//            form, det = +1; identity when J_t has no rotational part).
//            Runs on `threads` threads over fixed blocks of triangles;
//            sums are reduced per block in block order, so the result is
//            bit-identical for any thread count.
//   global   K u = b with K the cotangent stiffness matrix (= −L of
//            libblend/core/laplacian.h, unclamped) and b_i = Σ_t A_t R_t ∇φ_{t,i}.
//            K is positive semi-definite with the constants (translations)
//            as null space. The energy is translation invariant, so pinning
//            one vertex (vertex 0 keeps its initial position) removes the
//            null space without changing the minimiser up to translation:
//            K_ff (n−1)×(n−1) is SPD and is factored ONCE, in precompute()
//            (in the first solve() that iterates, for the plane start:
//            a start within energy_tolerance then needs no factorization);
//            each iteration is one 2-column back-substitution.
//   line     u ← u + τ (u_global − u) with τ the largest step in (0, 1] that
//   search   keeps every triangle's signed area positive: for each triangle
//            the signed area along the segment is a quadratic in τ whose
//            smallest positive root is computed analytically; τ = min(1,
//            step_fraction · min_t root_t). The result is verified and τ
//            halved if round-off ever produced a non-positive area, so no
//            triangle that was positive can flip. Along the segment the
//            energy with the old rotations is a convex quadratic minimised
//            at τ = 1, so E never increases (the local step lowers it
//            further).
//   stop     when (E_prev − E) ≤ relative_tolerance · E_prev after a full
//            (unshortened) step, or E ≤
//            energy_tolerance (an exact isometry has no relative progress
//            to measure), or after max_iterations; the report says which.
//
// Guarantee: every triangle of the result has positive signed UV area
// (orientation of the input's vertex order = of its normals; no mirror
// image) whenever the initial map had none flipped (the Tutte start has none
// up to round-off; the report counts them). Local injectivity only: the free
// boundary may in principle overlap itself far away (not checked).
//
// Errors (SolverError, message prefixed "arap_param: "): V not n×3 finite,
// F indices out of range or repeated within a face, fewer than one face,
// a vertex used by no face, a degenerate (zero-area) triangle (named), an
// edge used twice in the same direction (inconsistent orientation or
// non-manifold), not a disk (boundary loop count ≠ 1 or Euler characteristic
// V − E + F ≠ 1), solve() before precompute(), UV of the wrong size or with
// a flipped / degenerate triangle, invalid options, a failed factorization.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <string>
#include <vector>

#include "solvers/linear/linear_solver.h"

namespace blend::solvers {

/// n×3 vertex positions, row-major (the layout of blend::MatX3 / OpenMesh).
using MatX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// m×3 triangle vertex indices, row-major (the layout of blend::MatX3i).
using MatX3int = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// n×2 planar coordinates, row-major.
using MatX2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

/// The starting map of the iterations.
enum class ArapInit {
  /// Tutte embedding, uniform (graph) weights, boundary on a circle whose
  /// perimeter is the 3-D boundary length, vertices spaced by 3-D arc
  /// length. Guaranteed injective (positive weights + convex boundary).
  tutte,
  /// Harmonic map: cotangent weights, same circle. Cotangent weights can be
  /// negative (obtuse triangles) and then void Tutte's guarantee: if the
  /// harmonic map has a flipped triangle, Tutte is used instead (reported).
  harmonic,
  /// Least-squares conformal map (Lévy et al. 2002), free boundary, two
  /// boundary vertices pinned at their 3-D distance. Usually injective but
  /// not guaranteed: with a flip, Tutte is used instead (reported).
  lscm,
  /// Orthogonal projection onto the area-weighted least-squares plane,
  /// viewed from the side the mean normal points to (so the map keeps the
  /// orientation of the normals). O(n + m), no linear solve: the start of
  /// choice for nearly flat patches (a thin-plate), where it is close to an
  /// isometry and the iterations converge in few steps. Any flipped
  /// triangle (the surface folds over the plane) falls back to LSCM, then
  /// to Tutte (reported).
  plane,
};

/// "tutte", "harmonic", "lscm", "plane".
std::string to_string(ArapInit init);

/// The distortion energy minimised by the iterations.
enum class ParamEnergy {
  /// As-rigid-as-possible (Liu et al. 2008): fixed global matrix, factored
  /// once; one 2-column back-substitution per iteration. Finite for
  /// degenerate triangles, so where its unconstrained minimum has flipped
  /// triangles (camelhead.off has hundreds) the injective iterations end
  /// `blocked` with collapsing triangles instead.
  arap,
  /// Symmetric Dirichlet Σ A_t (σ1² + σ2² + σ1⁻² + σ2⁻²), a barrier
  /// (infinite at zero area), minimised by SLIM (Rabinovich et al. 2017):
  /// the global step solves the reweighted proxy Σ A_t ‖W_t (J_t − R_t)‖²
  /// with W_t = U diag(w) Uᵀ, w_i² = (1 + σ_i)(1 + σ_i²)/σ_i³, whose
  /// gradient equals the energy's; its 2(n−1) system (u and v coupled) has
  /// a fixed pattern: analysed once, refactored numerically every
  /// iteration. Line search: flip bound, then halving until the energy
  /// does not increase. Reported energy: SD/Σ A_t − 4 (0 ⇔ isometry).
  symmetric_dirichlet,
  /// ARAP plus a barrier on each triangle's area ratio det J_t that is zero
  /// above `barrier_area` and infinite at 0 (IPC's clamped log barrier,
  /// Li et al. 2020): ψ(x) = −(x − δ)² ln(x/δ) for 0 < x < δ,
  ///
  ///   f(u) = [Σ_t A_t ‖J_t − R_t‖²_F + μ Σ_t A_t ψ(det J_t)] / Σ_t A_t.
  ///
  /// Descent direction: the ARAP global step with the barrier's gradient
  /// added to its right-hand side, d = K⁻¹(b − ½μ∇Φ) − u, i.e. the gradient
  /// preconditioned by the FIXED, prefactored ARAP matrix (the accelerated
  /// quadratic proxy of Kovalsky et al. 2016 with the ARAP proxy); where no
  /// triangle is below δ it is exactly the ARAP step. Line search: the flip
  /// bound, then halving until Armijo's condition on f holds. One
  /// back-substitution per iteration, as for `arap`; unlike `arap` the
  /// steps are not throttled to zero by triangles that ARAP would flip,
  /// because the barrier's gradient turns the direction away from
  /// collapsing them. Reported energy and history: f; the ARAP part alone
  /// is ArapParamReport::arap_energy.
  arap_barrier,
};
std::string to_string(ParamEnergy energy);

/// Options of the parameterization. Invalid values make precompute() throw.
struct ArapParamOptions {
  ArapInit init = ArapInit::tutte;
  ParamEnergy energy = ParamEnergy::arap;
  /// Local-global iterations at most (≥ 0; 0 returns the initial map).
  int max_iterations = 1000;
  /// Stop when (E_prev − E) ≤ relative_tolerance · E_prev (≥ 0).
  double relative_tolerance = 1e-6;
  /// Stop when the normalised energy E ≤ energy_tolerance (≥ 0): E is the
  /// mean squared distance of J_t from a rotation, so 1e-16 is a strain of
  /// about 1e-8.
  double energy_tolerance = 1e-16;
  /// Fraction of the flip-free maximal step taken when the line search
  /// limits it, in (0, 1) (Smith & Schaefer use 0.8–0.9).
  double step_fraction = 0.8;
  /// Threads for the per-triangle / per-vertex passes (≥ 0; 0: the
  /// hardware concurrency, capped at 8). Results do not depend on it.
  int threads = 0;
  /// LinearSolver backend (make_linear_solver) for the global step and the
  /// initial maps.
  std::string backend = "cholmod";
  LinearSolverOptions solver_options{};
  /// false: plain Liu et al. iterations (full global steps, triangles may
  /// flip); for comparisons only.
  bool line_search = true;
  /// Keep the normalised energy after every iteration in the report.
  bool record_history = true;
  /// Anderson acceleration (solvers/deform/anderson.h) with this history, in
  /// [0, 50]; 0 (default) is the plain iteration. ARAP energy only (ignored
  /// for symmetric Dirichlet). Each iteration first tries the extrapolation
  /// of the last global steps and keeps it only if no triangle flips and the
  /// energy drops below the current one; otherwise the usual flip-free line
  /// search runs on the plain global step, so the guarantees (no flips,
  /// energy non-increasing) are those of the plain iteration. After 3
  /// refusals in a row (typically: the flip barrier limits the steps) the
  /// rest of the solve runs plain.
  int anderson = 0;
  /// arap_barrier: the barrier weight μ (> 0). Smaller weights let the
  /// triangles that ARAP would flip get closer to collapse, which throttles
  /// the flip-bounded steps (docs/parameterization.md compares weights).
  double barrier_weight = 1.0;
  /// arap_barrier: the area ratio det J below which the barrier acts, in
  /// (0, 1).
  double barrier_area = 0.1;
};

/// Throws SolverError ("ARAP parameterization: ...") for invalid options,
/// including an unknown backend name. precompute() calls it first.
void check_options(const ArapParamOptions& options);

/// Why the iterations stopped.
enum class ArapStop {
  relative_change,   ///< converged: relative energy decrease below tolerance
  energy_tolerance,  ///< converged: energy below energy_tolerance
  max_iterations,    ///< not converged: iteration limit reached
  stalled,           ///< not converged: the line search could not move (τ = 0)
  /// not converged: 5 iterations in a row whose step the line search had to
  /// shorten made less than relative_tolerance progress. The injective
  /// infimum of the ARAP energy lies on the boundary of the injective maps
  /// (the unconstrained ARAP minimum has flipped triangles; triangles
  /// collapse towards zero area instead of flipping). Use a barrier energy
  /// for such inputs (see docs/parameterization.md).
  blocked,
};
std::string to_string(ArapStop stop);

/// Diagnostics of initialize() + solve().
struct ArapParamReport {
  ArapInit init_requested = ArapInit::tutte;
  ArapInit init_used = ArapInit::tutte;  ///< differs after a fallback (LSCM or Tutte)
  int init_flipped = 0;  ///< flipped triangles of the requested initial map
  int iterations = 0;
  bool converged = false;
  ArapStop stop = ArapStop::max_iterations;
  double initial_energy = 0.0;  ///< normalised E of the initial map
  double energy = 0.0;          ///< normalised E at the end
  /// Normalised ARAP energy Σ A ‖J − R‖² / Σ A of the result, whatever the
  /// energy minimised (equal to `energy` for ParamEnergy::arap).
  double arap_energy = 0.0;
  /// (E_prev − E)/E_prev of the last iteration (0 without iterations).
  double relative_change = 0.0;
  /// E after iteration k (k = 0: initial map), when record_history.
  std::vector<double> energy_history;
  int flipped = 0;        ///< triangles with signed UV area ≤ 0 at the end
  int limited_steps = 0;  ///< iterations whose step the line search shortened
  double min_step = 1.0;  ///< smallest τ taken
  SolveReport last_solve;  ///< the last global step's linear solve
  // Timings (seconds, wall clock).
  double precompute_seconds = 0.0;  ///< frames, stiffness, analysis + factorization
  double init_seconds = 0.0;        ///< initial map (its own factorization included)
  double solve_seconds = 0.0;       ///< all iterations
  double local_seconds = 0.0;       ///< of which local steps (+ energy)
  double global_seconds = 0.0;      ///< of which right-hand sides + back-substitutions
  double line_search_seconds = 0.0; ///< of which line searches
  /// Anderson extrapolations taken / refused (flip or no energy decrease);
  /// both 0 when options.anderson = 0.
  int anderson_accepted = 0;
  int anderson_rejected = 0;
  double seconds_per_iteration() const {
    return iterations > 0 ? solve_seconds / iterations : 0.0;
  }
};

/// Stateful tier: precompute once per mesh, then initialise / iterate.
///
///   ArapParameterizer p;
///   p.precompute(V, F, {.threads = 2});
///   MatX2 uv = p.initialize();       // Tutte by default
///   ArapParamReport r = p.solve(uv); // iterates in place
///
/// Not thread-safe (one object per thread); movable, not copyable.
class ArapParameterizer {
 public:
  ArapParameterizer();
  ~ArapParameterizer();
  ArapParameterizer(ArapParameterizer&&) noexcept;
  ArapParameterizer& operator=(ArapParameterizer&&) noexcept;
  ArapParameterizer(const ArapParameterizer&) = delete;
  ArapParameterizer& operator=(const ArapParameterizer&) = delete;

  /// Validates V (n×3) and F (m×3) (see the error list above), builds the
  /// per-triangle frames and the stiffness matrix, and factors the pinned
  /// global system (the plane start: the first solve() that iterates
  /// factors it, and reports a failure). O(n + m) plus the factorization. A
  /// failed precompute() leaves the object not ready().
  void precompute(const Eigen::Ref<const MatX3d>& V, const Eigen::Ref<const MatX3int>& F,
                  const ArapParamOptions& options = {});

  /// The initial map of options().init (with the fallback to Tutte
  /// described at ArapInit), n×2. Records init_* and init_seconds in the
  /// report of the next solve().
  MatX2 initialize();

  /// Iterates from `uv` (n×2, every triangle with positive signed area,
  /// else SolverError) and overwrites it with the result. Any number of
  /// calls; each starts a fresh report (keeping the init_* fields and
  /// timings of the last initialize()).
  ArapParamReport solve(MatX2& uv);

  bool ready() const;
  const ArapParamOptions& options() const;
  /// The boundary loop (vertex indices), walking with the surface on the
  /// left (counter-clockwise in UV).
  const std::vector<int>& boundary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Result of the one-shot function.
struct ArapParamResult {
  MatX2 uv;  ///< n×2
  ArapParamReport report;
};

/// One-shot tier: precompute + initialize + solve.
ArapParamResult arap_parameterize(const Eigen::Ref<const MatX3d>& V,
                                  const Eigen::Ref<const MatX3int>& F,
                                  const ArapParamOptions& options = {});

/// Per-triangle distortion of a planar map, aggregated. J_t is the Jacobian
/// from the triangle's isometric 2-D frame to UV with singular values
/// σ1 ≥ σ2 (σ2 < 0 when flipped). Means are weighted by 3-D area. Flipped or
/// degenerate UV triangles (signed area ≤ 0) are counted and excluded from
/// every other statistic (their distortion is infinite).
struct UvDistortion {
  int triangles = 0;
  int flipped = 0;  ///< signed UV area ≤ 0
  /// Area distortion max(r, 1/r), r = UV area / 3-D area = σ1σ2 (1: kept).
  double area_max = 0.0, area_mean = 0.0;
  /// Conformal (angle) distortion σ1/σ2 (1: angles kept).
  double conformal_max = 0.0, conformal_mean = 0.0;
  /// Absolute corner-angle error |θ_uv − θ_3d| in degrees (corners weighted
  /// equally in the mean).
  double angle_error_deg_max = 0.0, angle_error_deg_mean = 0.0;
  /// Symmetric Dirichlet energy Σ A_t (σ1² + σ2² + σ1⁻² + σ2⁻²) / Σ A_t
  /// (4 for an isometry).
  double symmetric_dirichlet = 0.0;
  /// max over edges |ℓ_uv − ℓ_3d| / ℓ_3d (0 for an isometry).
  double edge_length_error_max = 0.0;
  /// Total UV area / total 3-D area.
  double area_ratio = 0.0;
};

/// Distortion of UV (n×2) as a map of the triangles F of V. Throws
/// SolverError on mismatched sizes, indices out of range or a degenerate
/// 3-D triangle.
UvDistortion uv_distortion(const Eigen::Ref<const MatX3d>& V, const Eigen::Ref<const MatX3int>& F,
                           const Eigen::Ref<const MatX2>& uv);

/// Signed area of every UV triangle (m), positive = counter-clockwise.
Eigen::VectorXd signed_uv_areas(const Eigen::Ref<const MatX3int>& F,
                                const Eigen::Ref<const MatX2>& uv);

}  // namespace blend::solvers
