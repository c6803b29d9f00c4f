#pragma once
// As-rigid-as-possible (ARAP) surface deformation, local-global
// (Sorkine & Alexa 2007, "As-rigid-as-possible surface modeling"), on a
// triangle mesh given as plain arrays. This is the reconstruction stage's
// default method (paper §3.3, eq. 17; DESIGN.md §1 stage 8): the patch P is
// deformed with p_i = 𝒫'_i on the constrained (smooth) vertices.
//
// Energy. With rest positions p (V0), deformed positions p', one rotation
// R_i ∈ SO(3) per vertex and rest edges e_jk = p_j − p_k,
//
//     E(p', R) = Σ_i Σ_{(j,k) ∈ cell(i)} c_ijk ‖(p'_j − p'_k) − R_i e_jk‖²
//
//   * SpokesAndRims (default; Chao et al. 2010, libigl's
//     ARAP_ENERGY_TYPE_SPOKES_AND_RIMS): cell(i) = the three edges of every
//     triangle incident to i, c = ½ cot of the angle opposite the edge in
//     that triangle. Each triangle's term is a P1 Dirichlet energy, so the
//     energy is ≥ 0 even with obtuse angles.
//   * Spokes (the original paper): cell(i) = the edges (i, j) of i's one
//     ring, c = w_ij = ½(cot α_ij + cot β_ij).
//
// Local step: R_i = argmax tr(R_iᵀ C_i), C_i = Σ c (p'_j − p'_k) e_jkᵀ, the
// rotation of C_i's SVD U Σ Vᵀ with the sign of the singular vectors of the
// smallest singular value flipped when det(U Vᵀ) < 0 (no reflections); done
// per vertex, independently, in parallel. The first local step of a solve
// computes it from the eigen-decomposition of C_iᵀC_i (closest_rotation);
// later ones by Newton's method on SO(3) from the cell's previous rotation
// (quadratic convergence to the same maximiser, with the eigen-decomposition
// as fallback). Each cell gathers its vertices' positions once and forms
// C_i = Σ_v (p'_v − p'_i) a_ivᵀ from precomputed stencil vectors a_iv.
// Internally the vertices are renumbered breadth-first so that a cell's
// vertices lie close in memory whatever the input's numbering; inputs and
// results use the caller's numbering. Global step: the Euler–Lagrange
// system K p' = b(R) with K = −L (cotangent Laplacian, positive
// semi-definite) restricted to the free vertices; K_ff is factored once per
// constrained set and x, y, z are solved in one 3-column call. Each step
// minimises E over its variables, so E never increases (up to the accuracy
// of the linear solve: exact for direct backends, approximate for "cg").
// Optionally (ArapOptions::anderson) the iteration is Anderson-accelerated
// with an energy safeguard, which keeps that guarantee.
//
// Conventions: V0 is #V by 3 rest positions, F is #F by 3 triangle vertex
// indices (any orientation; non-manifold input is accepted, the energy is
// defined per triangle), `constrained` lists the vertex indices whose
// deformed position is prescribed; row k of `targets` is the position of
// vertex constrained[k]. The constrained vertices' positions are returned
// exactly equal to the targets.
//
// Determinism: the local step computes every rotation and every right-hand
// side row independently (no racy accumulation) and sums energies over fixed
// blocks in a fixed order, so results are bit-identical for any num_threads.
//
// Errors: blend::solvers::SolverError, message prefixed "ARAP: ", for invalid
// options, V0 not finite, F indices out of range or repeated in a face,
// constrained indices out of range or repeated, an empty constrained set, a
// connected component (or a vertex in no triangle) without a constrained
// vertex, a singular constrained system, targets not #constrained by 3 or not
// finite, an initial guess not #V by 3 or not finite, solve() before a
// successful precompute(). Non-convergence is reported (converged = false),
// never thrown.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "solvers/common/cotan.h"
#include "solvers/linear/linear_solver.h"

namespace blend::solvers {

enum class ArapEnergy {
  SpokesAndRims,  ///< cells are the incident triangles' edges (default)
  Spokes,         ///< cells are the one-ring edges (Sorkine & Alexa 2007)
};

/// User parameters of ArapDeformer / arap_deform (all with defaults).
struct ArapOptions {
  ArapEnergy energy = ArapEnergy::SpokesAndRims;
  /// Stop when (E_{k−1} − E_k) ≤ tolerance · E_{k−1} (relative energy
  /// change of one local-global iteration), or when E_k falls to the
  /// rounding floor (see ArapResult::converged). Finite, ≥ 0.
  double tolerance = 1e-6;
  /// At most this many local-global iterations per solve(); ≥ 0 (0 returns
  /// the initial guess with the constraints applied, and its energy).
  int max_iterations = 100;
  /// Anderson acceleration of the local-global fixed point (Peng et al.
  /// 2018, "Anderson acceleration for geometry optimization and physics
  /// simulation"): the number m of previous iterates it combines, in
  /// [0, 50]; 0 (default) runs the plain local-global iteration. With m > 0
  /// every iteration proposes the Anderson extrapolation of the last m + 1
  /// global steps and keeps it only if its energy (with its best rotations)
  /// is below the last accepted energy; otherwise it takes the plain global
  /// step (one extra local step). So the energy still never increases.
  int anderson = 0;
  /// Threads for the local step and the right-hand side; 0 means the
  /// hardware concurrency, capped at 8. Results do not depend on it.
  int num_threads = 0;
  /// make_linear_solver name for the global step ("cholmod", "ldlt", "cg").
  std::string backend = "cholmod";
  LinearSolverOptions linear_solver{};
  /// Cotangent clamping / degenerate-face rule (see solvers/common/cotan.h).
  CotanOptions cotan{};
};

/// What one solve() did.
struct ArapResult {
  /// #V by 3 deformed positions; rows of constrained vertices equal the
  /// targets exactly.
  RowMatX3 positions;
  /// energy[0]: E of the initial guess (constraints applied) with its best
  /// rotations; energy[k]: E after iteration k (global then local step).
  /// Non-increasing (direct backends). Size iterations + 1.
  std::vector<double> energy;
  /// Local-global iterations performed (global solves).
  int iterations = 0;
  /// Anderson extrapolations rejected by the energy test (each cost one
  /// extra local step); 0 when options.anderson = 0.
  int anderson_rejected = 0;
  /// True when the relative energy change fell to options.tolerance, or E
  /// fell to the rounding floor (64·ε)²·Σ|c|‖e‖² of the energy (e.g. an
  /// exactly rigid target), within max_iterations.
  bool converged = false;
  /// Largest relative residual ‖K_ff x − b‖/‖b‖ over the global solves.
  double max_relative_residual = 0.0;
  /// Seconds of the precompute() this solve used (mesh data + factorization).
  double precompute_seconds = 0.0;
  /// Wall seconds of each iteration (global + local step), size iterations.
  std::vector<double> iteration_seconds;
  /// Totals over the iterations: right-hand side + linear solve (global)
  /// and rotation fit + energy (local, the initial one included).
  double global_step_seconds = 0.0;
  double local_step_seconds = 0.0;
  /// Wall seconds of the whole solve() (setup, initial local step, iterations).
  double solve_seconds = 0.0;
};

/// Stateful ARAP deformer: precompute once per mesh and constrained set,
/// solve for any number of target sets.
///
///   ArapDeformer arap;
///   arap.precompute(V0, F, handles);              // factors K_ff
///   ArapResult r = arap.solve(targets);            // reuses the factor
///   ArapResult r2 = arap.solve(targets2, r.positions);
///   arap.set_constrained(other_handles);           // refactors (only if the set changed)
///
/// Not thread-safe (one solve at a time per object); movable, not copyable.
class ArapDeformer {
 public:
  ArapDeformer();
  ~ArapDeformer();
  ArapDeformer(ArapDeformer&&) noexcept;
  ArapDeformer& operator=(ArapDeformer&&) noexcept;
  ArapDeformer(const ArapDeformer&) = delete;
  ArapDeformer& operator=(const ArapDeformer&) = delete;

  /// Builds the cotangent system of V0 (#V by 3 rest positions) and F (#F
  /// by 3 triangles), then factors it with `constrained` (vertex indices,
  /// unique, in range, at least one per connected component; any order)
  /// eliminated. The per-cell rest data (flat arrays of rest edges and
  /// weights) is built for the cells the iterations update, those with a
  /// free vertex in their one-ring; a cell of constrained vertices only is
  /// constant during a solve, and its energy is evaluated from its faces.
  /// So a problem with few free vertices among many costs O(#F) in cheap
  /// passes plus O(free) in cell data. Throws SolverError on invalid input;
  /// on a throw the object is not ready().
  void precompute(const Eigen::Ref<const RowMatX3>& V0, const Eigen::Ref<const RowMatX3i>& F,
                  const std::vector<int>& constrained, const ArapOptions& options = {});

  /// Replaces the constrained set on the precomputed mesh. The same set in
  /// any order only renumbers the target rows (no refactorization); a
  /// different set refactors K_ff (re-using the symbolic analysis when the
  /// pattern allows) and builds the cells it makes active. Throws
  /// SolverError before precompute() or on invalid indices; on a throw the
  /// object is not ready().
  void set_constrained(const std::vector<int>& constrained);

  /// Runs the local-global iterations. `targets` is #constrained by 3 (row k
  /// for constrained()[k]); `initial_guess` is #V by 3 or empty (then V0);
  /// its constrained rows are replaced by the targets. Reuses the
  /// factorization. Throws SolverError on invalid input or before a
  /// successful precompute().
  ArapResult solve(const Eigen::Ref<const RowMatX3>& targets,
                   const Eigen::Ref<const RowMatX3>& initial_guess = RowMatX3());

  /// Takes tolerance, max_iterations, anderson and num_threads from `options` for
  /// later solves (no refactorization). The other fields are fixed by
  /// precompute(): if they differ from the precomputed ones this throws
  /// SolverError (call precompute() again instead), leaving the object as it
  /// was. Also throws on invalid values or before precompute().
  void set_options(const ArapOptions& options);

  bool ready() const;
  /// The constrained set of the last precompute()/set_constrained(), in the
  /// caller's order (defines the rows of `targets`).
  const std::vector<int>& constrained() const;
  const ArapOptions& options() const;
  Eigen::Index num_vertices() const;
  /// Numeric factorizations of K_ff performed by this object (1 after
  /// precompute(); +1 per set_constrained() with a different set).
  int factorization_count() const;
  /// Seconds of the last precompute()/set_constrained() (mesh data +
  /// factorization).
  double precompute_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-shot ARAP: precompute + solve. Same arguments and errors as
/// ArapDeformer::precompute followed by ArapDeformer::solve.
ArapResult arap_deform(const Eigen::Ref<const RowMatX3>& V0, const Eigen::Ref<const RowMatX3i>& F,
                       const std::vector<int>& constrained,
                       const Eigen::Ref<const RowMatX3>& targets,
                       const Eigen::Ref<const RowMatX3>& initial_guess = RowMatX3(),
                       const ArapOptions& options = {});

/// The closest rotation to a 3×3 matrix C: argmax over R ∈ SO(3) of
/// tr(Rᵀ C), i.e. U Vᵀ from C = U Σ Vᵀ with the last singular vector's sign
/// flipped when det(C) < 0. Robust for rank-deficient C (rank ≥ 2 gives a
/// unique answer; rank ≤ 1 any maximiser). Exposed for testing and reuse
/// (e.g. 3-D lattice frames); the ARAP local step calls it per vertex.
Eigen::Matrix3d closest_rotation(const Eigen::Matrix3d& C);

}  // namespace blend::solvers
