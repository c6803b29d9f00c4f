#pragma once
// Stage 9 of the pipeline, "stitch" variant (DESIGN.md §1):
// merge the blended patch P′ into the base as one mesh.
//
//   1. footprint: the aligned thin-plate UV polygon (fit.aligned_uv on the
//      patch's boundary loop), grown by `band` × its UV bounding-box
//      diagonal;
//   2. hole: every base face of the fit region whose UV triangle
//      (fit.region_uv.uv) overlaps the grown footprint is removed (plus
//      enclosed kept pieces and pinched fans, so that the hole is a disk);
//      faces outside the region are never touched. When the removed set
//      reaches the region's boundary, a larger region around the fit's is
//      extracted and flattened (the patch carried into its UV map through
//      its barycentric positions, fit.map), at most max_region_growths
//      times; then InvalidInput asks for a larger region or a smaller band;
//   3. gap: the annulus between the patch's boundary loop (at its aligned
//      UV) and the hole's boundary loop (at its region UV) is triangulated by
//      CGAL's 2-D constrained Delaunay triangulation (both loops inserted as
//      constraints, faces kept by nesting level), without Steiner points, so
//      every gap triangle joins one patch boundary vertex and hole boundary
//      vertices or vice versa;
//   4. lift: gap triangles use the 3-D positions of the loop vertices (P′
//      on the patch side, the base on the hole side), oriented like the base;
//   5. relax: relax_iterations rounds of tangential Laplacian smoothing of
//      the hole's boundary vertices (each moved in its tangent plane and
//      projected back onto the removed base faces), which evens the gap
//      triangles' shapes; patch vertices never move.
//
// Result: one manifold, consistently oriented mesh, vertices ordered as the
// kept base vertices (in base order) followed by the patch vertices (in
// patch order), no isolated vertices. A closed base stays closed and its
// genus is unchanged (the hole is a disk and the gap an annulus).
//
// Errors:
//   InvalidInput   transfer/base mismatch (region indices out of range,
//                  UV sizes wrong), non-finite positions, negative band or
//                  relax_iterations, footprint+band reaching the region
//                  boundary, nothing to remove
//   TopologyError  the patch's boundary is not a single loop, the removed
//                  faces do not form a disk (hole boundary not one loop),
//                  the patch's boundary loop self-overlaps in UV or crosses
//                  the hole's, the CDT leaves the annulus not triangulable
//                  without new vertices, or the merged mesh is non-manifold
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "libblend/pipeline/transfer.h"

namespace blend {

struct StitchOptions {
  /// Extra band removed around the footprint, as a fraction of the
  /// footprint's UV bounding-box diagonal (≥ 0).
  double band = 0.05;
  /// Tangential smoothing of the hole-boundary vertices that the gap
  /// triangles join (0: none).
  int relax_iterations = 3;
  /// Step of each relaxation round towards the neighbours' mean (0 < relax_step ≤ 1).
  double relax_step = 0.5;
  /// Hole-boundary vertices on a base edge whose dihedral (normal) angle
  /// exceeds this stay put, so that sharp creases are not cut.
  double relax_feature_angle_deg = 30.0;
  /// When the hole would reach the boundary of the fit's region (which hugs
  /// the patch), a larger region is extracted around it (geodesic radius
  /// (band distance + 4 × the region's longest edge) × 2^k, k = 0, 1, ...)
  /// and flattened, at most this many times; 0: the fit's region only.
  int max_region_growths = 3;
  /// Parameterization of a grown region (as FitOptions::parameterize).
  ParameterizeOptions parameterize{.arap = {.init = solvers::ArapInit::lscm}};
};

struct StitchResult {
  Mesh mesh;                          ///< the single merged mesh
  std::vector<int> patch_vertex;      ///< merged-mesh vertex of each blended-patch vertex
  std::vector<int> base_vertex;       ///< merged-mesh vertex of each base vertex, -1 when removed
  int base_faces_removed = 0;
  int gap_triangles = 0;
  int region_growths = 0;             ///< larger regions made (0: the fit's region sufficed)
  int hole_boundary_vertices = 0;     ///< vertices on the hole's boundary loop
  int patch_boundary_vertices = 0;    ///< vertices on the patch's boundary loop
  std::vector<std::string> warnings;
};

/// Stitches transfer.blended into `base`. `transfer` must be the result of
/// blend::transfer(patch, base, ...) on this same base (it uses
/// transfer.blended, transfer.fit.region, transfer.fit.region_uv and
/// transfer.fit.aligned_uv).
StitchResult stitch(const Mesh& base, const TransferResult& transfer,
                    const StitchOptions& options = {});

}  // namespace blend
