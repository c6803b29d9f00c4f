#pragma once
// Stage 5 of the pipeline (DESIGN.md §1, paper §3.2 eq. 12): flatten a
// triangulated disk — the thin-plate or the base region — into the plane by
// ARAP parameterization (Liu et al. 2008), free boundary, from an injective
// Tutte start kept injective by a flip-preventing line search. The numerics
// live in solvers/deform/arap_param.h; this is the Mesh-side entry point.
//
// Orientation: the UV map keeps the orientation of the surface normals (the
// right-hand rule on each face's vertex order): every triangle of the result
// has positive signed UV area, so a patch and a base region whose normals
// agree are never mirror images of each other. A mesh with reversed faces
// gets the mirror-image map, again positive w.r.t. its own faces.
//
// Errors (checked on entry, message prefixed by options.what):
//   InvalidInput   non-finite coordinates, degenerate (zero-area) faces,
//                  isolated vertices, invalid options (the solver's message)
//   TopologyError  non-manifold or inconsistently oriented mesh,
//                  non-triangle faces, or not a topological disk (the message
//                  gives the boundary loop count, Euler characteristic and
//                  component count)
//   SolverError    a failed factorization
// Non-convergence is not an error: see report.converged / report.stop.
#include <string>

#include "libblend/core/mesh.h"
#include "solvers/deform/arap_param.h"

namespace blend {

struct ParameterizeOptions {
  /// Iterations, tolerances, init, threads, backend (solvers/deform/arap_param.h).
  solvers::ArapParamOptions arap{};
  /// Name used in error messages ("patch", "base region", ...).
  std::string what = "mesh";
  /// A mesh whose vertices all lie within planar_tolerance × its bounding-box
  /// diagonal of a plane (and whose projection has no flipped triangle) is
  /// flattened exactly by that projection — an isometry, no iterations.
  /// 0 disables the shortcut.
  double planar_tolerance = 1e-12;
};

struct ParameterizeResult {
  /// n×2 UV coordinates, one row per mesh vertex (same units as the mesh:
  /// the map is as close to an isometry as ARAP gets).
  solvers::MatX2 uv;
  /// Iterations, energies, convergence, flips, init used, timings.
  solvers::ArapParamReport report;
  /// Flipped triangles, area / angle distortion, symmetric Dirichlet energy.
  solvers::UvDistortion distortion;
  /// True when the planar shortcut was taken (report.iterations = 0).
  bool planar = false;
  double validate_seconds = 0.0;  ///< mesh checks + matrix extraction
  double total_seconds = 0.0;
};

/// Flattens a disk-topology triangle mesh. O(n) checks, one factorization,
/// O(n) per iteration plus a 2-column back-substitution.
ParameterizeResult parameterize(const Mesh& mesh, const ParameterizeOptions& options = {});

/// The UV map as a mesh (z = 0), same connectivity: for --uv-out and
/// inspection. Throws InvalidInput when uv is not n×2.
Mesh uv_mesh(const Mesh& mesh, const Eigen::Ref<const solvers::MatX2>& uv);

}  // namespace blend
