#pragma once
// Mesh repair: turns a messy triangle mesh (a scan, a sculpt as published)
// into one that blend::validate() accepts, with CGAL's Polygon Mesh
// Processing doing the work and every change counted (docs/repair.md).
//
//   RepairResult r = repair(io::read_mesh("ogre.obj"));
//   for (const auto& line : r.report.changes) std::cerr << line << "\n";
//   io::write_mesh(r.mesh, "ogre-fixed.obj");
//
// The steps, in order (each can be switched off where it makes sense):
//   1. soup: merge duplicate points, drop isolated points, drop faces that
//      repeat a vertex and duplicate faces (PMP polygon-soup repair);
//   2. orient the soup (PMP::orient_polygon_soup): faces whose orientation
//      disagrees with their neighbours are reversed, points on non-manifold
//      edges and vertices are duplicated so that the soup is a manifold;
//   3. build a CGAL::Surface_mesh, triangulate polygons (soup input only);
//   4. degenerate faces: needles and caps (PMP remove_almost_degenerate_faces),
//      then exactly flat faces (PMP remove_degenerate_faces);
//   5. non-manifold vertices left by step 4 (PMP duplicate_non_manifold_vertices);
//   6. connected components: keep all, the significant ones or the N largest;
//   7. closed components face outward (PMP is_outward_oriented /
//      reverse_face_orientations);
//   8. back to a blend::Mesh, validated.
// Holes are not filled: an open surface stays open. Vertex colours are not
// carried over.
//
// Errors: InvalidInput before any work on an empty mesh (no vertices or no
// faces), a non-finite coordinate or, for the soup overload, a vertex index
// out of range or a face with fewer than 3 vertices; InvalidOption (an
// InvalidInput) naming a bad option; InvalidInput when nothing is left
// (every face degenerate or removed); TopologyError when
// split_non_manifold_vertices is false and the mesh has non-manifold
// vertices or edges.
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "libblend/core/validate.h"

namespace blend {

/// Which connected components (of faces, edge-connected) repair() keeps.
enum class KeepComponents {
  All,          ///< every component
  Significant,  ///< those whose area exceeds (negligible_size · bbox diagonal)²
  Largest,      ///< the keep_count largest by face count
};

struct RepairOptions {
  /// Points at bit-identical positions become one (closes cracks whose two
  /// sides share positions; a face left with a repeated vertex is dropped
  /// and counted as degenerate).
  bool merge_duplicate_points = true;
  /// Remove the vertices no face uses. Vertices that lose their last face
  /// in a later step are always removed; with false the input's isolated
  /// vertices are kept, appended after the others in input order (the
  /// result is then not ok() for validate()).
  bool remove_isolated_vertices = true;
  /// Split non-manifold vertices (and the endpoints of non-manifold edges
  /// of a soup) into one vertex per fan. Every later step needs a manifold
  /// mesh, so with false such a mesh is refused (TopologyError) instead.
  bool split_non_manifold_vertices = true;
  /// Remove zero-area faces, needles and caps.
  bool remove_degenerate_faces = true;
  /// A face is a needle when its longest edge is more than needle_threshold
  /// times its shortest; its shortest edge is collapsed (which also removes
  /// the face on the other side of that edge). Must be ≥ 1. The default
  /// touches only true defects: a sculpt or CAD mesh has no valid triangle
  /// a thousand times longer than wide.
  double needle_threshold = 1000.0;
  /// A face is a cap when its largest angle exceeds this many degrees; its
  /// longest edge is flipped. In (90, 180]; 180 turns cap repair off (only
  /// exactly flat faces are then removed).
  double cap_angle_deg = 179.0;
  /// Closed components are made to face outward (each on its own, nested
  /// shells included). Faces that disagree with their neighbours are always
  /// reversed (step 2: a mesh needs a consistent orientation); per
  /// component the majority keeps its orientation.
  bool fix_orientation = true;
  /// Which components to keep. Significant by default: it drops debris and
  /// keeps the real parts of a model (ogre.obj has 44 components, small
  /// parts among them; keeping only the largest would drop 58% of its faces).
  KeepComponents keep = KeepComponents::Significant;
  /// With KeepComponents::Largest: how many of the largest to keep (≥ 1).
  int keep_count = 1;
  /// With KeepComponents::Significant: a component whose surface area is at
  /// most (negligible_size · bounding-box diagonal)² is removed; 0 removes
  /// none. ≥ 0. When every component is that small, none is removed. PMP's
  /// own default, 0.01, removes one of ogre.obj's 768-face parts (area 0.17,
  /// threshold 0.21); 0.001 removes only debris.
  double negligible_size = 0.001;
};

/// Every change repair() made, counted. Counts refer to elements of the
/// input unless said otherwise.
struct RepairReport {
  int vertices_before = 0;  ///< input vertices, isolated included
  int faces_before = 0;     ///< input faces
  int vertices_after = 0;
  int faces_after = 0;

  int duplicate_points_merged = 0;    ///< points removed by merging (step 1)
  int isolated_vertices_removed = 0;  ///< isolated in the input or after faces were removed
  int duplicate_faces_removed = 0;    ///< same vertex set as another face (soup input)
  /// Degenerate faces (a repeated vertex after merging, exactly flat, a
  /// needle or a cap by the options' thresholds) that were removed or
  /// reshaped: their number before step 4 minus their number after it, plus
  /// those dropped in step 1.
  int degenerate_faces_removed = 0;
  int degenerate_faces_left = 0;        ///< degenerate faces PMP could not repair
  int non_manifold_edges_split = 0;     ///< edges with 3+ faces (soup input)
  int non_manifold_vertices_split = 0;  ///< vertices split into one per fan
  int vertices_added_by_splitting = 0;  ///< the copies those splits made
  int faces_reoriented = 0;             ///< faces reversed to agree with their neighbours
  int components_reoriented = 0;        ///< closed components turned outward
  int faces_in_reoriented_components = 0;
  int polygons_triangulated = 0;  ///< soup faces with more than 3 vertices
  int components_before = 0;      ///< after splitting, before step 6
  int components_removed = 0;
  int faces_in_removed_components = 0;
  int components_after = 0;

  /// validate(result.mesh).ok(), and its problems (empty when valid).
  bool valid = false;
  std::vector<std::string> problems;
  /// One human-readable line per kind of change that happened, in step
  /// order (empty: the mesh needed no repair).
  std::vector<std::string> changes;
};

struct RepairResult {
  Mesh mesh;
  RepairReport report;
};

/// Checks every option; throws InvalidOption naming the first bad one
/// (its JSON path, e.g. "needle_threshold").
void validate(const RepairOptions& options);

/// Repairs a mesh (see the header comment for the steps).
RepairResult repair(const Mesh& mesh, const RepairOptions& options = {});

/// Repairs a face soup: V is n×3, faces are vertex-index lists of 3 or
/// more vertices (as for validate()). Unlike a Mesh, a soup can hold
/// non-manifold edges, inconsistently oriented neighbours and duplicate
/// faces, which this overload repairs too.
RepairResult repair(const Eigen::Ref<const MatX3>& V, const std::vector<std::vector<int>>& faces,
                    const RepairOptions& options = {});

}  // namespace blend
