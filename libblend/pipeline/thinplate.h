#pragma once
// Stage 2 of the pipeline (paper §3.1 "Removing features from the patch",
// eq. 10, figure 8; DESIGN.md §1 stage 2): the thin-plate 𝒫, a smooth
// version of the patch P with the same connectivity that equals P on the
// smooth vertices and minimises the biharmonic energy over the feature
// vertices.
//
// Biharmonic (default): Q = L M⁻¹ L (L the cotangent Laplacian, negative
// semi-definite; M the lumped mass matrix), minimise xᵀ Q x per coordinate
// with x_s = P_s on I_smooth:  Q_ff x_f = −Q_fs x_s. Only the columns of L
// on the free vertices are needed: with A = L[:, f], Q_ff = Aᵀ M⁻¹ A and
// Q_fs x_s = Aᵀ M⁻¹ (L x̃) with x̃ = x with the free rows zeroed; so Q is
// never formed in full (sparse products only, cost ∝ the feature size).
// Q_ff is ill-conditioned (κ ~ κ(L)²): the solve is checked by its residual
// and refined iteratively (ThinPlateOptions::refinement_*), and a residual
// above max_residual is reported in warnings.
//
// Split (ThinPlateMethod::Split, an approximation, two Laplacian solves):
// y = M⁻¹ L P (the mean-curvature normal) is kept on the smooth vertices that
// have no feature neighbour and interpolated harmonically over the features
// and their first smooth ring (L y = 0 there); then L x = M y is solved on
// the features with x_s = P_s. Better conditioned (κ ~ κ(L)) but not the
// energy minimiser of eq. 10; docs/segmentation.md compares the two.
//
// Smooth vertices are copied, never solved: 𝒫_s == P_s bit for bit.
#include <string>
#include <vector>

#include "libblend/core/laplacian.h"
#include "libblend/core/mesh.h"
#include "solvers/linear/linear_solver.h"

namespace blend {

struct SegmentResult;

enum class ThinPlateMethod {
  Biharmonic,  ///< Q = L M⁻¹ L, eq. 10 (default)
  Split,       ///< two Laplacian solves, see the header comment
};

struct ThinPlateOptions {
  ThinPlateMethod method = ThinPlateMethod::Biharmonic;
  MassType mass = MassType::Voronoi;
  /// Linear solver backend by name ("cholmod", "ldlt", "cg", "mg-pcg",
  /// "multigrid", or a registered one). An algebraic multigrid gets the free
  /// vertices' [1 x y z] as its near-null space (biharmonic method), and
  /// "mg-pcg" / "multigrid" run with solvers::fourth_order_multigrid_options.
  std::string solver = "cholmod";
  /// Relative residual target of iterative backends (finite, > 0).
  double tolerance = 1e-10;
  /// "mg-pcg" / "multigrid": connected components of the system (free
  /// vertices coupled through its stencil) with at most this many unknowns
  /// are factored directly (CHOLMOD), the larger ones solved by the multigrid (solvers::MultigridOptions::
  /// direct_component_size); 0 puts every component in the multigrid
  /// (>= 0). Below about this size a direct factor is faster on the fill
  /// (docs/multigrid.md, "Small components").
  int multigrid_direct_size = 100000;
  /// Columns whose relative residual exceeds this get iterative refinement
  /// (direct backends), finite, ≥ 0.
  double refinement_threshold = 1e-10;
  /// At most this many refinement steps (≥ 0).
  int max_refinement_steps = 3;
  /// A final relative residual above this is reported in warnings (> 0).
  double max_residual = 1e-6;
  /// Threads of the backend (CHOLMOD factors the systems of separate
  /// features in parallel); 0: hardware concurrency, at most 8 (>= 0). The
  /// result does not depend on it.
  int num_threads = 0;
};

struct ThinPlateDiagnostics {
  int free_vertices = 0;    ///< |I_feature|
  int fixed_vertices = 0;   ///< |I_smooth|
  long long system_nonzeros = 0;  ///< stored nonzeros of the factored matrix (or both, split)
  /// Relative residual ‖Ax − b‖/‖b‖ of the (last) solve, max over x, y, z;
  /// for Split the larger of its two solves.
  double relative_residual = 0.0;
  int refinement_steps = 0;  ///< refinement steps of the last solve (sum for Split)
  /// Iterations of the last solve, max over x, y, z (and over Split's two
  /// solves): 1 for direct backends, CG / multigrid iterations otherwise.
  int iterations = 0;
  bool converged = true;     ///< the backend's verdict (cg)
  double max_displacement = 0.0;  ///< max ‖𝒫_i − P_i‖
  double seconds_build = 0.0;     ///< operators and system assembly
  double seconds_factor = 0.0;    ///< analysis + factorization
  double seconds_solve = 0.0;
  double seconds_total = 0.0;
};

struct ThinPlateResult {
  MatX3 positions;  ///< 𝒫 (n×3); rows of smooth vertices equal P exactly
  Mesh mesh;        ///< the patch's connectivity with `positions`
  std::vector<std::string> warnings;
  ThinPlateDiagnostics diagnostics;
};

/// Stateful tier: factors once for a patch and a feature set, then solves
/// for any positions of the fixed vertices (e.g. after moving the smooth
/// region) without refactoring.
class ThinPlateSolver {
 public:
  /// Builds and factors the system. `feature` lists the free vertices
  /// (I_feature, any order, unique, in range); every other vertex is fixed.
  /// Throws InvalidInput (bad index, duplicates, every vertex free, invalid
  /// options, NaN coordinates / degenerate faces / isolated vertices via
  /// validate), TopologyError (non-manifold patch; a connected component
  /// without any fixed vertex, named, whose thin-plate is undetermined),
  /// SolverError (factorization failure, unknown backend). A failed
  /// precompute leaves the solver not ready().
  void precompute(const Mesh& patch, const std::vector<int>& feature,
                  const ThinPlateOptions& options = {});
  /// The same with the patch's cotangent Laplacian already at hand
  /// (cotan_laplacian(patch), symmetric and stored in full, as a caller that
  /// factors several plates of one patch has it): it is copied, not
  /// computed again, and must be that matrix. Throws InvalidInput when it
  /// is not n×n.
  void precompute(const Mesh& patch, const std::vector<int>& feature,
                  const ThinPlateOptions& options, const SparseMatrix& laplacian);
  /// Thin-plate for vertex positions V (n×3): rows of the fixed vertices are
  /// the constraints and are copied to the result; rows of the free
  /// vertices are ignored. Throws InvalidInput (wrong size, non-finite
  /// fixed rows), SolverError (not ready, non-finite solution).
  MatX3 solve(const Eigen::Ref<const MatX3>& V);
  bool ready() const { return ready_; }
  const std::vector<int>& free() const { return free_; }
  const std::vector<int>& fixed() const { return fixed_; }
  /// Timings and the residual of the last solve.
  const ThinPlateDiagnostics& diagnostics() const { return diag_; }

 private:
  void precompute_with(const Mesh& patch, const std::vector<int>& feature,
                       const ThinPlateOptions& options, const SparseMatrix* laplacian);
  bool ready_ = false;
  ThinPlateOptions options_;
  Eigen::Index n_ = 0;
  std::vector<int> free_, fixed_;
  ThinPlateDiagnostics diag_;
  // Biharmonic: A = L[:, f], inverse mass, L (for L x̃).
  SparseMatrix L_, A_;
  Eigen::VectorXd inv_mass_, mass_;
  std::unique_ptr<solvers::LinearSolver> solver_;
  // Split: y unknowns (free ∪ first smooth ring) and their coupling.
  std::vector<int> y_unknown_, y_known_;
  SparseMatrix Lyk_, Lfs_;
  std::unique_ptr<solvers::LinearSolver> y_solver_;
};

/// One-shot thin-plate of `patch` with the free vertices `feature`
/// (I_feature); see ThinPlateSolver for the errors. An empty `feature`
/// returns the patch unchanged (with a warning).
ThinPlateResult thin_plate(const Mesh& patch, const std::vector<int>& feature,
                           const ThinPlateOptions& options = {});

/// Same, with the feature set of a segmentation of `patch`.
ThinPlateResult thin_plate(const Mesh& patch, const SegmentResult& segmentation,
                           const ThinPlateOptions& options = {});

}  // namespace blend
