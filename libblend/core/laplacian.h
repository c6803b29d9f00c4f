#pragma once
// Discrete differential operators on triangle meshes (Botsch et al. 2010,
// ch. 3; Meyer et al. 2003 for the mixed Voronoi areas).
//
// Convention (DESIGN.md): the cotangent Laplacian L is NEGATIVE
// semi-definite,
//     L_ij = ½ (cot α_ij + cot β_ij)  for an edge ij,   L_ii = −Σ_j L_ij,
// so L·1 = 0 and L ≈ M Δ (Δ the Laplace–Beltrami operator, M the mass
// matrix). For positions x on a surface, −M⁻¹ L x ≈ 2 H n (H mean
// curvature, n the outward unit normal).
//
// cotan_laplacian and mass_diagonal are the mesh-agnostic operators of
// solvers/common/cotan.h applied to the mesh's arrays (one implementation for both
// layers); they throw SolverError ("cotan: ...") for non-finite points or a
// face that repeats a vertex.
#include "libblend/core/mesh.h"

namespace blend {

struct LaplacianOptions {
  /// Each cotangent is clamped to [−max_cot, max_cot]. cot θ = 1e4 is an
  /// angle of about 1e−4 rad: slivers stay bounded instead of dominating the
  /// system. Obtuse angles keep their (negative) cotangents, so the matrix
  /// stays the exact P1 finite-element stiffness matrix on sane meshes,
  /// which keeps it negative semi-definite and reproduces linear functions.
  double max_cot = 1e4;
  /// Faces with area ≤ degenerate_area_ratio · (longest edge)² contribute
  /// nothing (their cotangents are undefined).
  double degenerate_area_ratio = 1e-12;
};

/// Cotangent Laplacian (n×n, symmetric, negative semi-definite).
SparseMatrix cotan_laplacian(const Mesh& mesh, const LaplacianOptions& options = {});

enum class MassType {
  Barycentric,  ///< one third of each incident face's area
  Voronoi,      ///< mixed Voronoi areas (Meyer et al.): obtuse faces split ½/¼/¼
};

/// Lumped (diagonal) mass matrix; its entries sum to the surface area.
SparseMatrix mass_matrix(const Mesh& mesh, MassType type = MassType::Voronoi);

/// Diagonal of the lumped mass matrix as a vector.
Eigen::VectorXd mass_diagonal(const Mesh& mesh, MassType type = MassType::Voronoi);

/// Per-face gradient of piecewise-linear functions: G is (3m)×n, rows
/// 3f..3f+2 hold the x, y, z components of the gradient in face f.
/// Degenerate faces get zero rows.
SparseMatrix gradient(const Mesh& mesh);

/// Divergence of per-face vector fields (3m stacked as in gradient()) to
/// vertices, integrated (weak form): D = −Gᵀ T with T the 3m diagonal of
/// face areas, so that D G = L (the cotangent Laplacian without clamping).
SparseMatrix divergence(const Mesh& mesh);

}  // namespace blend
