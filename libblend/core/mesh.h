#pragma once
// The one mesh type of libblend: OpenMesh's array-kernel triangle mesh with
// double-precision points and normals, plus zero-copy Eigen views.
//
// OpenMesh's array kernel stores the points contiguously (one Vec3d per
// vertex, no padding), so an n×3 row-major Eigen::Map over them costs nothing;
// every stage reads and writes positions through these views instead of
// copying n×3 matrices.
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace blend {

struct MeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  using Color = OpenMesh::Vec3uc;
  VertexAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
};

using Mesh = OpenMesh::TriMesh_ArrayKernelT<MeshTraits>;
using VH = Mesh::VertexHandle;
using FH = Mesh::FaceHandle;
using EH = Mesh::EdgeHandle;
using HH = Mesh::HalfedgeHandle;

/// n×3 row-major matrix: the layout of OpenMesh's point array.
using MatX3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// m×3 integer matrix of triangle vertex indices.
using MatX3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
using PointsMap = Eigen::Map<MatX3>;
using ConstPointsMap = Eigen::Map<const MatX3>;
using SparseMatrix = Eigen::SparseMatrix<double>;
using Triplet = Eigen::Triplet<double>;

static_assert(sizeof(Mesh::Point) == 3 * sizeof(double),
              "Eigen views require unpadded double points");

/// Zero-copy writable view of the mesh's points as an n×3 matrix. Valid until
/// vertices are added or garbage-collected.
PointsMap points(Mesh& mesh);
/// Zero-copy read-only view of the mesh's points.
ConstPointsMap points(const Mesh& mesh);

/// Triangle vertex indices (m×3). Throws InvalidInput on a non-triangle face.
MatX3i faces(const Mesh& mesh);

/// Builds a mesh from positions (n×3) and triangles (m×3). Throws
/// InvalidInput on out-of-range indices or a triangle OpenMesh cannot add
/// (complex edge/vertex), naming the triangle.
Mesh make_mesh(const Eigen::Ref<const MatX3>& V, const Eigen::Ref<const MatX3i>& F);

/// Same connectivity, new positions (n×3 must match the vertex count).
Mesh with_points(const Mesh& mesh, const Eigen::Ref<const MatX3>& V);

}  // namespace blend
