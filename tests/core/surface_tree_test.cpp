// libblend/core/surface_tree.h against brute force over every triangle.
#include "libblend/core/surface_tree.h"

#include <gtest/gtest.h>

#include <random>

#include "libblend/core/errors.h"
#include "libblend/core/spatial.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

// The closest point by trying every face (the peer answer).
SurfaceTree::Hit brute_force(const Mesh& m, const Eigen::Vector3d& q) {
  const MatX3i F = faces(m);
  const auto X = points(m);
  SurfaceTree::Hit best;
  best.squared_distance = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const auto t = closest_point_on_triangle(q, X.row(F(f, 0)).transpose(),
                                             X.row(F(f, 1)).transpose(), X.row(F(f, 2)).transpose());
    const double d2 = (t.point - q).squaredNorm();
    if (d2 < best.squared_distance) best = {static_cast<int>(f), t.bary, t.point, d2};
  }
  return best;
}

}  // namespace

TEST(SurfaceTree, MatchesBruteForceOnASphere) {
  const Mesh m = test::icosphere(2);
  const SurfaceTree tree(m);
  const MatX3i F = faces(m);
  const auto X = points(m);
  std::mt19937 gen(7);
  std::normal_distribution<double> n01;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d q(n01(gen), n01(gen), n01(gen));
    const auto hit = tree.closest(q);
    const auto ref = brute_force(m, q);
    EXPECT_NEAR(hit.squared_distance, ref.squared_distance, 1e-12);
    EXPECT_NEAR(tree.squared_distance(q), ref.squared_distance, 1e-12);
    // The face and weights reproduce the point.
    const Eigen::Vector3d p = hit.bary[0] * X.row(F(hit.face, 0)).transpose() +
                              hit.bary[1] * X.row(F(hit.face, 1)).transpose() +
                              hit.bary[2] * X.row(F(hit.face, 2)).transpose();
    EXPECT_LT((p - hit.point).norm(), 1e-12);
    EXPECT_GE(hit.bary.minCoeff(), 0.0);
    EXPECT_NEAR(hit.bary.sum(), 1.0, 1e-12);
  }
}

TEST(SurfaceTree, PointAboveAGridProjectsStraightDown) {
  const Mesh m = test::grid(8, 8, 2.0, 2.0);
  const SurfaceTree tree(m);
  const auto hit = tree.closest({0.37, 1.21, 0.5});
  EXPECT_NEAR(hit.point.x(), 0.37, 1e-14);
  EXPECT_NEAR(hit.point.y(), 1.21, 1e-14);
  EXPECT_NEAR(hit.point.z(), 0.0, 1e-14);
  EXPECT_NEAR(hit.squared_distance, 0.25, 1e-14);
}

TEST(SurfaceTree, BoxKeepsTheFacesThatMeetItAndRefusesAnEmptyOne) {
  // Two large triangles: a query box inside one of them, away from every
  // corner, still finds it (faces are kept by their bounding box).
  MatX3 V(4, 3);
  V << 0, 0, 0, 10, 0, 0, 10, 10, 0, 0, 10, 0;
  MatX3i F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  const Mesh m = make_mesh(V, F);
  const SurfaceTree tree(m, Eigen::Vector3d(6, 2, -1), Eigen::Vector3d(7, 3, 1));
  const auto hit = tree.closest({6.5, 2.5, 0.3});
  EXPECT_EQ(hit.face, 0);
  EXPECT_NEAR(hit.squared_distance, 0.09, 1e-14);
  EXPECT_THROW(SurfaceTree(m, Eigen::Vector3d(20, 20, 20), Eigen::Vector3d(21, 21, 21)),
               InvalidInput);
}
