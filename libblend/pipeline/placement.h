#pragma once
// Placement references (paper §3.2, eq. 11; DESIGN.md stage 3): which patch
// vertices correspond to which points of the base. They seed the base
// region and drive the 2-D alignment.
#include <string>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

/// One correspondence: patch vertex → base vertex, or → a base surface point
/// given as a face and barycentric weights (of the face's vertices in
/// OpenMesh's face-vertex order).
struct Reference {
  int patch_vertex = -1;
  int base_vertex = -1;  ///< ≥ 0 for a vertex reference
  int base_face = -1;    ///< ≥ 0 for a surface-point reference
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
};

enum class ReferenceStrategy {
  /// Closest points on the base surface (a face and barycentric weights),
  /// k of them spread over the contact footprint: the patch vertices whose
  /// surface distance is within `band` of the closest one's, thinned to k by
  /// farthest-point sampling from the closest pair. Works on bases coarser
  /// than the patch and gives the rotation a wide lever.
  spread,
  /// The paper's: the k closest (patch vertex, base vertex) pairs.
  closest,
};

struct AutoReferenceOptions {
  /// Number of references (paper: 20).
  int k = 20;
  ReferenceStrategy strategy = ReferenceStrategy::spread;
  /// spread: the distance band, as a fraction of the patch's bounding-box
  /// diagonal, above the closest pair's distance. Fewer than k candidates
  /// in the band: the k closest pairs are the candidates.
  double band = 0.05;
  /// Refuse a patch whose closest vertex is farther from the base than
  /// max_distance × the patch's bounding-box diagonal (it was probably not
  /// placed near the base at all).
  double max_distance = 1.0;
};

/// Automatic references with distinct patch vertices. spread: surface
/// references (SurfaceTree), the closest pair first, then farthest-point
/// order. closest: vertex references, the k closest pairs, closest first
/// (ties broken by patch vertex index), from a k-d tree over the base
/// vertices. Throws InvalidInput when k < 2, a mesh is empty, or the patch
/// is farther than max_distance from the base.
std::vector<Reference> auto_references(const Mesh& patch, const Mesh& base,
                                       const AutoReferenceOptions& options = {});

/// Checks references against the meshes: at least 2, indices in range,
/// barycentric weights finite, non-negative and summing to 1 (±1e-6), no patch
/// vertex used twice. Throws InvalidInput naming the offending reference.
void check_references(const std::vector<Reference>& refs, const Mesh& patch, const Mesh& base);

/// 3-D point of a reference on the base.
Eigen::Vector3d reference_point(const Mesh& base, const Reference& ref);

/// Base vertices a reference touches: its vertex, or its face's three
/// vertices (sorted, unique over all references). Used as region seeds.
std::vector<int> reference_seeds(const Mesh& base, const std::vector<Reference>& refs);

}  // namespace blend
