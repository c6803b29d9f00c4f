// libblend/core/geometry.h and libblend/core/mesh.h views.
#include "libblend/core/geometry.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "libblend/core/errors.h"
#include "tests/test_support.h"

using namespace blend;

TEST(Mesh, PointsViewIsZeroCopy) {
  Mesh m = test::grid(2, 2);
  auto X = points(m);
  EXPECT_EQ(X.rows(), 9);
  EXPECT_EQ(X.data(), m.point(VH(0)).data());
  X(4, 2) = 0.25;  // writes through to the mesh
  EXPECT_DOUBLE_EQ(m.point(VH(4))[2], 0.25);
  const Mesh& cm = m;
  EXPECT_EQ(points(cm).data(), X.data());
}

TEST(Mesh, MakeMeshRejectsBadTriangles) {
  MatX3 V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  MatX3i F(1, 3);
  F << 0, 1, 3;
  EXPECT_THROW(make_mesh(V, F), InvalidInput);
  F << 0, 1, 1;
  EXPECT_THROW(make_mesh(V, F), InvalidInput);
  // Three triangles on one edge: OpenMesh cannot represent it.
  MatX3 W(5, 3);
  W << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  MatX3i G(3, 3);
  G << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  EXPECT_THROW(make_mesh(W, G), TopologyError);
}

TEST(Mesh, FacesRoundTrip) {
  const Mesh m = test::icosphere(1);
  const MatX3i F = faces(m);
  const Mesh r = make_mesh(points(m), F);
  EXPECT_EQ(faces(r), F);
}

TEST(Geometry, AreasNormalsAndVolumeOfASphere) {
  const Mesh m = test::icosphere(4);
  const double area = surface_area(m);
  EXPECT_NEAR(area, 4 * M_PI, 0.01 * 4 * M_PI);
  EXPECT_LT(area, 4 * M_PI);  // inscribed polyhedron
  EXPECT_NEAR(signed_volume(m), 4.0 / 3.0 * M_PI, 0.015 * 4.0 / 3.0 * M_PI);
  EXPECT_GT(signed_volume(m), 0.0);
  const auto X = points(m);
  for (auto w : {VertexNormalWeighting::Area, VertexNormalWeighting::Angle}) {
    const MatX3 N = vertex_normals(m, w);
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      EXPECT_NEAR(N.row(i).norm(), 1.0, 1e-12);
      EXPECT_GT(N.row(i).dot(X.row(i)), 0.999);
    }
  }
  const MatX3 FN = face_normals(m);
  const Eigen::VectorXd A = face_areas(m);
  // Σ A_f n_f = 0 on a closed surface.
  EXPECT_LT((A.asDiagonal() * FN).colwise().sum().norm(), 1e-12);
}

TEST(Geometry, NormalsAtGivenPositionsAreThoseOfTheMovedMesh) {
  // A rigid motion of the positions turns every normal by its rotation.
  const Mesh sphere = test::icosphere(2);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, -0.5).normalized()).toRotationMatrix();
  const MatX3 X = (points(sphere) * R.transpose()).rowwise() + Eigen::RowVector3d(3.0, -1.0, 2.0);
  const MatX3 fn = face_normals(sphere, X), fn0 = face_normals(sphere);
  EXPECT_LT((fn - fn0 * R.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  for (auto w : {VertexNormalWeighting::Area, VertexNormalWeighting::Angle}) {
    const MatX3 vn = vertex_normals(sphere, X, w), vn0 = vertex_normals(sphere, w);
    EXPECT_LT((vn - vn0 * R.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  }
  // The mesh's own points are untouched; a wrong row count is refused.
  EXPECT_LT((vertex_normals(sphere) - points(sphere)).cwiseAbs().maxCoeff(), 0.05);
  EXPECT_THROW(face_normals(sphere, X.topRows(5)), InvalidInput);
  EXPECT_THROW(vertex_normals(sphere, X.topRows(5)), InvalidInput);
}

TEST(Geometry, EdgeLengthAndBoundingBox) {
  const Mesh m = test::grid(4, 4, 2.0, 2.0);
  // 40 axis edges of 0.5 and 16 diagonals of 0.5·√2.
  EXPECT_NEAR(mean_edge_length(m), (40 * 0.5 + 16 * 0.5 * std::sqrt(2.0)) / 56.0, 1e-14);
  EXPECT_NEAR(bounding_box_diagonal(m), 2.0 * std::sqrt(2.0), 1e-14);
  const Eigen::VectorXd A = face_areas(m);
  EXPECT_NEAR(A.sum(), 4.0, 1e-14);
  const MatX3 N = face_normals(m);
  for (Eigen::Index f = 0; f < N.rows(); ++f) EXPECT_NEAR(N(f, 2), 1.0, 1e-14);
}
