#pragma once
// Per-element geometric quantities: face areas and normals, vertex normals,
// edge lengths, bounding box. Results are Eigen arrays indexed like the
// mesh's vertices/faces (OpenMesh's own normal properties are not used, so
// the mesh is never modified).
#include "libblend/core/mesh.h"

namespace blend {

/// Face areas (m).
Eigen::VectorXd face_areas(const Mesh& mesh);

/// Unit face normals (m×3), right-hand rule on the face's vertex order.
/// A degenerate face gets the zero vector.
MatX3 face_normals(const Mesh& mesh);
/// The same for the mesh's connectivity at positions X (n×3), without a copy
/// of the mesh. Throws InvalidInput when X has not one row per vertex.
MatX3 face_normals(const Mesh& mesh, const Eigen::Ref<const MatX3>& X);

enum class VertexNormalWeighting {
  Area,   ///< faces weighted by area (sum of unnormalised face normals)
  Angle,  ///< faces weighted by the incident angle (Thürmer & Wüthrich)
};

/// Unit vertex normals (n×3). A vertex whose weighted sum vanishes (isolated,
/// or only degenerate faces) gets the zero vector.
MatX3 vertex_normals(const Mesh& mesh,
                     VertexNormalWeighting weighting = VertexNormalWeighting::Angle);
/// The same at positions X (n×3); throws InvalidInput when X has not one row
/// per vertex.
MatX3 vertex_normals(const Mesh& mesh, const Eigen::Ref<const MatX3>& X,
                     VertexNormalWeighting weighting = VertexNormalWeighting::Angle);

/// Mean length of the mesh's edges (0 for a mesh without edges).
double mean_edge_length(const Mesh& mesh);

/// Diagonal length of the axis-aligned bounding box (0 when empty).
double bounding_box_diagonal(const Mesh& mesh);

/// Total surface area.
double surface_area(const Mesh& mesh);

/// Signed enclosed volume (divergence theorem); positive for a closed mesh
/// with outward normals. Meaningless for open meshes.
double signed_volume(const Mesh& mesh);

}  // namespace blend
