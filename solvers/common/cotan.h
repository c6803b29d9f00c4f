#pragma once
// Mesh-agnostic cotangent operators from plain arrays: V (#V by 3 positions)
// and F (#F by 3 triangle vertex indices). The solver layer knows no mesh
// type; libblend/core/laplacian.h builds the same operators from a blend::Mesh.
//
// Conventions (DESIGN.md §1, identical to libblend/core/laplacian.h):
//   * The cotangent Laplacian L is NEGATIVE semi-definite,
//       L_ij = ½ (cot α_ij + cot β_ij) for an edge ij,  L_ii = −Σ_j L_ij,
//     so L·1 = 0; boundary edges have a single cotangent.
//   * Cotangents are clamped to [−max_cot, max_cot]; faces with area ≤
//     degenerate_area_ratio·(longest edge)² contribute nothing (their
//     cotangents are undefined). On sane meshes the matrix is the exact P1
//     finite-element stiffness matrix, so it reproduces linear functions.
//   * Lumped mass: barycentric (⅓ of each incident face's area) or mixed
//     Voronoi (Meyer et al. 2003; obtuse faces split ½/¼/¼). Entries sum to
//     the surface area.
//
// Errors: SolverError (message prefixed "cotan: ") when V is not #V×3 or has
// non-finite entries, when F has an index outside [0, #V) or a face with a
// repeated vertex.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

#include "solvers/linear/solver_error.h"

namespace blend::solvers {

/// #V by 3 row-major positions (the layout of blend::MatX3 and of
/// OpenMesh's point array, so blend::points(mesh) passes without a copy).
using RowMatX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #F by 3 row-major triangle vertex indices (the layout of blend::MatX3i).
using RowMatX3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct CotanOptions {
  /// Each cotangent is clamped to [−max_cot, max_cot] (1e4 ≈ an angle of
  /// 1e−4 rad), so slivers stay bounded. Must be > 0.
  double max_cot = 1e4;
  /// Faces with area ≤ degenerate_area_ratio · (longest edge)² get zero
  /// cotangents. Must be ≥ 0.
  double degenerate_area_ratio = 1e-12;
};

/// Half cotangents per face corner: C(f, k) = ½ cot(angle of face f at its
/// corner k), i.e. the weight of the edge opposite corner k, the edge
/// (F(f,(k+1)%3), F(f,(k+2)%3)), within face f. Degenerate faces get 0.
/// Returns #F by 3. Throws SolverError on invalid V / F / options.
Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> cotan_half_weights(
    const Eigen::Ref<const RowMatX3>& V, const Eigen::Ref<const RowMatX3i>& F,
    const CotanOptions& options = {});

/// Cotangent Laplacian L (#V by #V, symmetric, negative semi-definite,
/// compressed column storage, full — both triangles stored). Vertices in no
/// face get an empty row and column. Throws SolverError on invalid input.
Eigen::SparseMatrix<double> cotan_laplacian(const Eigen::Ref<const RowMatX3>& V,
                                            const Eigen::Ref<const RowMatX3i>& F,
                                            const CotanOptions& options = {});

/// The cotangent Laplacian assembled from precomputed half weights W
/// (#F by 3, as returned by cotan_half_weights), for callers that need both.
/// Same result as cotan_laplacian. Throws SolverError if W.rows() != F.rows()
/// or an index of F is outside [0, num_vertices).
Eigen::SparseMatrix<double> laplacian_from_half_weights(
    Eigen::Index num_vertices, const Eigen::Ref<const RowMatX3i>& F,
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>& W);

enum class MassKind {
  Barycentric,  ///< one third of each incident face's area
  Voronoi,      ///< mixed Voronoi areas (Meyer et al. 2003)
};

/// Diagonal of the lumped mass matrix (#V entries, summing to the surface
/// area; 0 for vertices in no face). Throws SolverError on invalid input.
Eigen::VectorXd mass_diagonal(const Eigen::Ref<const RowMatX3>& V,
                              const Eigen::Ref<const RowMatX3i>& F,
                              MassKind kind = MassKind::Voronoi);

/// Checks V (finite entries) and F (indices in [0, #V), no face with a
/// repeated vertex). Throws SolverError whose message starts with
/// `who` + ": " and names the first offending row.
void validate_triangles(const Eigen::Ref<const RowMatX3>& V, const Eigen::Ref<const RowMatX3i>& F,
                        const char* who);

/// Connected components of the vertex graph induced by F: returns one label
/// per vertex in [0, count), labels numbered in order of their smallest
/// vertex; a vertex in no face is a component of its own. `count` receives
/// the number of components. Throws SolverError on invalid F.
Eigen::VectorXi vertex_components(Eigen::Index num_vertices, const Eigen::Ref<const RowMatX3i>& F,
                                  int& count);

/// A breadth-first order of the vertex graph induced by F, one component
/// after the other (each from its smallest vertex; a vertex in no face is
/// its own): order[new] = old, a permutation of [0, num_vertices).
/// Neighbours end up close in the order, so per-vertex passes over one-rings
/// stay in cache whatever the input's numbering. F's indices must be in
/// range (validated by the callers, e.g. cotan_half_weights).
std::vector<int> breadth_first_order(Eigen::Index num_vertices, const Eigen::Ref<const RowMatX3i>& F);

}  // namespace blend::solvers
