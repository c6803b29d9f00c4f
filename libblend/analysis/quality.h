#pragma once
// Mesh-quality report: angles, aspect ratios, degenerate
// and flipped faces, non-manifold elements, boundary loops, genus,
// components and self-intersections (CGAL's Polygon_mesh_processing), plus a
// symmetric point-to-surface distance between two meshes. docs/quality.md
// defines every number. JSON: experiments/quality_report.h.
#include <memory>
#include <string>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

struct QualityOptions {
  /// Count intersecting face pairs (CGAL self_intersections); off: -1.
  bool self_intersections = true;
  /// A face is degenerate when its area ≤ degenerate_tolerance × (longest
  /// edge)² (or its longest edge is 0).
  double degenerate_tolerance = 1e-12;
};

struct QualityReport {
  int vertices = 0, faces = 0;
  /// Over the non-degenerate faces, degrees.
  double min_angle_deg = 0, mean_angle_deg = 0, share_below_10deg = 0, share_above_150deg = 0;
  /// Aspect ratio = longest edge / (2√3 × inradius): 1 for an equilateral
  /// triangle; nearest-rank quantiles over the non-degenerate faces.
  double aspect_p50 = 0, aspect_p90 = 0, aspect_p99 = 0, aspect_max = 0;
  int degenerate_faces = 0;
  int flipped_faces = 0;  ///< against the neighbours' orientation (see docs/quality.md)
  int non_manifold_edges = 0, non_manifold_vertices = 0;
  int boundary_loops = 0, genus = 0, components = 0;
  int self_intersections = -1;        ///< pairs of intersecting faces; -1 when not computed
  int isolated_vertices = 0;          ///< vertices in no face (not counted as components)
  int euler_characteristic = 0;       ///< V − E + F over the used vertices
  bool closed() const { return boundary_loops == 0 && non_manifold_edges == 0 && faces > 0; }
  bool manifold() const { return non_manifold_edges == 0 && non_manifold_vertices == 0; }
};

/// The report of `mesh` (any triangle soup that OpenMesh holds; non-triangle
/// faces: InvalidInput). Genus per component from χ = 2 − 2g − b, summed;
/// only meaningful when manifold().
QualityReport mesh_quality(const Mesh& mesh, const QualityOptions& options = {});

struct SurfaceDistance {
  double hausdorff = 0, rms = 0, mean = 0;
  int samples = 0;  ///< vertices measured (both ways together)
};

/// Symmetric point-to-surface distance between two meshes: the vertices of
/// each to the closest point on the other's triangles (exact, AABB tree);
/// hausdorff = the largest, rms/mean over both vertex sets together.
/// Throws InvalidInput when either mesh has no face or non-finite points.
SurfaceDistance surface_distance(const Mesh& a, const Mesh& b);

/// The distance between `patch` and the part of `mesh` that lies over it:
/// every patch vertex to the closest point of mesh, and every mesh vertex
/// whose closest point on patch is not on patch's boundary (within 1e-9 ×
/// patch's bounding-box diagonal) and whose normal (area-weighted) faces the
/// same way as that patch face's (so that the far side of a thin body does
/// not count) to that point. For a merged mesh and the
/// blended patch it carries, this is how faithfully the single mesh carries
/// the detail (0 when it contains the patch exactly, as stitch does).
/// Throws InvalidInput like surface_distance.
SurfaceDistance region_distance(const Mesh& mesh, const Mesh& patch);

/// Point-to-surface distance queries against a mesh's non-degenerate
/// triangles (SurfaceTree: a CGAL AABB tree, built once). With a box, only
/// the triangles whose bounding box meets [lo, hi] are kept. Throws InvalidInput when the
/// mesh has non-finite points or no triangle is kept; `name` is the mesh's
/// name in that message.
class SurfaceLocator {
 public:
  explicit SurfaceLocator(const Mesh& mesh, const std::string& name = "mesh");
  SurfaceLocator(const Mesh& mesh, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                 const std::string& name = "mesh");
  ~SurfaceLocator();
  SurfaceLocator(SurfaceLocator&&) noexcept;
  SurfaceLocator& operator=(SurfaceLocator&&) noexcept;
  /// Squared distance from x to the nearest kept triangle.
  double squared_distance(const Eigen::Vector3d& x) const;
  double distance(const Eigen::Vector3d& x) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace blend
