#pragma once
// Mesh side of the surface multigrid: a coarsening hierarchy of a
// triangle mesh and the prolongation operators between its levels, handed
// to the mesh-agnostic solver layer (solvers/multigrid/multigrid.h).
//
// Coarsening: OpenMesh's decimater (DecimaterT with ModQuadricT — quadric
// error, Garland & Heckbert 1997 — and ModNormalFlippingT as the fold-over
// guard), each level decimated from the previous one to about `ratio` of
// its vertices, until a level has at most `coarsest_vertices`. Halfedge
// collapses keep surviving vertices in place, so coarse vertices are a
// subset of the fine positions.
//
// Prolongation by projection (the simple alternative to the intrinsic
// prolongation of Liu et al. 2021, and close to the graph/projection
// prolongation of Wiersma et al. 2023): every fine vertex is projected onto
// the closest point of the coarse surface (among the faces around its
// `search_neighbours` nearest coarse vertices); its row of P holds the
// barycentric coordinates of that point in the coarse triangle (weights
// ≥ 0, sum 1, so constants and — on flat regions — linear functions are
// reproduced). A fine vertex that survived into the coarse level gets the
// unit row of itself.
//
// Cost: decimation O(n log n) (the decimater's heap), projection
// O(n · k log n) (k-d tree queries), run on `threads` threads; the hierarchy
// does not depend on the thread count. Build once per mesh and reuse for
// every system on it (screened Laplacian, constrained Laplacian,
// bi-Laplacian): only the Galerkin products depend on the matrix.
//
// Errors: InvalidInput for an empty mesh, non-triangle faces, non-finite
// points, invalid options.
#include <memory>
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "solvers/linear/linear_solver.h"
#include "solvers/multigrid/multigrid.h"

namespace blend {

struct HierarchyOptions {
  /// Target vertex ratio coarse/fine per level, in (0, 1).
  double ratio = 0.25;
  /// Stop when a level has at most this many vertices (>= 4).
  int coarsest_vertices = 500;
  /// At most this many levels, finest included (>= 1).
  int max_levels = 16;
  /// ModNormalFlippingT: a collapse may turn no face normal by more than
  /// this (degrees, in (0, 180]).
  double max_normal_deviation_deg = 60.0;
  /// ModAspectRatioT: a collapse may not create a triangle whose aspect
  /// ratio exceeds this (unless it improves it); 0 disables. Slivers in the
  /// coarse mesh spoil the energy stability of the prolongation.
  double max_aspect_ratio = 5.0;
  /// Nearest coarse vertices whose incident faces are candidates for the
  /// projection of a fine vertex (>= 1).
  int search_neighbours = 8;
  /// Threads for the projection (>= 1).
  int threads = 2;
};

/// A mesh hierarchy: coarse meshes and the prolongations between levels.
struct MeshHierarchy {
  /// Coarse levels 1 … L (level 0 is the input mesh, not copied).
  std::vector<Mesh> coarse;
  /// P_l: (#V of level l) × (#V of level l+1), barycentric rows.
  solvers::MultigridHierarchy prolongation;
  double decimation_seconds = 0.0;
  double projection_seconds = 0.0;
  /// Vertices per level, finest first.
  std::vector<int> level_vertices;
};

/// Builds the hierarchy of `mesh` (its own vertex order is level 0's).
/// Stops early when the decimater cannot reach ~ratio (boundary and
/// normal-flip limits): the coarsest level is then the last one that shrank.
MeshHierarchy build_hierarchy(const Mesh& mesh, const HierarchyOptions& options = {});

/// Barycentric prolongation from `coarse` to `fine` by closest-point
/// projection (#V(fine) × #V(coarse)); see the header comment.
SparseMatrix projection_prolongation(const Mesh& fine, const Mesh& coarse,
                                     int search_neighbours = 8, int threads = 2);

/// A geometric multigrid LinearSolver on `hierarchy`, for systems on the
/// mesh's vertices (free = empty) or on the free vertices only (free = the
/// unknowns of the system in order, e.g. FixedQuadratic::free(); Dirichlet
/// constraints by restriction). mg.pcg picks "mg-pcg" over "multigrid".
std::unique_ptr<solvers::LinearSolver> make_geometric_multigrid(
    const MeshHierarchy& hierarchy, const std::vector<int>& free = {},
    const solvers::LinearSolverOptions& options = {},
    const solvers::MultigridOptions& mg = {});

/// Registers `name` with solvers::register_linear_solver as a geometric
/// multigrid on `hierarchy` (copied into the factory), restricted to `free`
/// (empty: all vertices), so that any stage taking a backend name can use
/// it. Use the free set the stage will eliminate: with FixedQuadratic that is
/// every vertex not in `known`, in increasing order. Returns nothing; remove
/// with solvers::unregister_linear_solver(name).
void register_geometric_multigrid(const std::string& name, const MeshHierarchy& hierarchy,
                                  const std::vector<int>& free = {},
                                  const solvers::MultigridOptions& mg = {});

}  // namespace blend
