// libblend/core/spatial.h: k-d tree against brute force; closest point of a
// triangle; 2-D triangle location.
#include "libblend/core/spatial.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/test_support.h"

using namespace blend;

TEST(PointTree, NearestMatchesBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  MatX3 P(500, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) << u(rng), u(rng), u(rng);
  const PointTree tree(P);
  EXPECT_EQ(tree.size(), 500);
  for (int q = 0; q < 100; ++q) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    Eigen::Index best;
    const double d2 = (P.rowwise() - x.transpose()).rowwise().squaredNorm().minCoeff(&best);
    const auto hit = tree.nearest(x);
    EXPECT_EQ(hit.index, best);
    EXPECT_NEAR(hit.squared_distance, d2, 1e-15);
    const auto k = tree.nearest(x, 5);
    ASSERT_EQ(k.size(), 5u);
    EXPECT_EQ(k[0].index, best);
    for (size_t i = 1; i < k.size(); ++i) EXPECT_LE(k[i - 1].squared_distance, k[i].squared_distance);
  }
  EXPECT_EQ(PointTree(MatX3(0, 3)).nearest(Eigen::Vector3d::Zero()).index, -1);
}

TEST(TriangleLocator2, FindsContainingTriangleAndWeightsReproducePoint) {
  const Mesh g = test::grid(7, 5, 2.0, 1.0);
  const auto X = points(g);
  const TriangleLocator2::MatX2 uv = X.leftCols<2>();
  const MatX3i F = faces(g);
  const TriangleLocator2 loc(uv, F);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(0, 2), uy(0, 1);
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector2d p(ux(rng), uy(rng));
    const auto l = loc.locate(p, 0.0);
    ASSERT_GE(l.face, 0);
    EXPECT_GE(l.bary.minCoeff(), -1e-12);
    EXPECT_NEAR(l.bary.sum(), 1.0, 1e-12);
    Eigen::Vector2d r = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) r += l.bary[k] * uv.row(F(l.face, k)).transpose();
    EXPECT_LT((r - p).norm(), 1e-12);
  }
  // Outside: not found, unless within the tolerance (snapped onto the edge).
  EXPECT_EQ(loc.locate({2.1, 0.5}, 0.0).face, -1);
  const auto snapped = loc.locate({2.0 + 1e-7, 0.5}, 1e-6);
  ASSERT_GE(snapped.face, 0);
  EXPECT_NEAR(snapped.distance, 1e-7, 1e-12);
}

TEST(ClosestPointOnTriangle, EachVoronoiRegion) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  struct Case {
    Eigen::Vector3d p, point, bary;
  };
  const Case cases[] = {
      {{-1, -1, 2}, a, {1, 0, 0}},                          // vertex a
      {{2, -0.5, 0}, b, {0, 1, 0}},                         // vertex b
      {{-0.5, 3, -1}, c, {0, 0, 1}},                        // vertex c
      {{0.5, -1, 1}, {0.5, 0, 0}, {0.5, 0.5, 0}},           // edge ab
      {{-2, 0.25, 0}, {0, 0.25, 0}, {0.75, 0, 0.25}},       // edge ac
      {{1, 1, 0.5}, {0.5, 0.5, 0}, {0, 0.5, 0.5}},          // edge bc
      {{0.25, 0.25, 3}, {0.25, 0.25, 0}, {0.5, 0.25, 0.25}}, // face
  };
  for (const Case& k : cases) {
    const TrianglePoint t = closest_point_on_triangle(k.p, a, b, c);
    EXPECT_LT((t.point - k.point).norm(), 1e-15) << k.p.transpose();
    EXPECT_LT((t.bary - k.bary).norm(), 1e-15) << k.p.transpose();
  }
}

TEST(ClosestPointOnTriangle, NoSampleOfTheTriangleIsCloser) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  constexpr int kSamples = 60;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)),
        c(u(rng), u(rng), u(rng)), p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    const TrianglePoint t = closest_point_on_triangle(p, a, b, c);
    EXPECT_GE(t.bary.minCoeff(), 0.0);
    EXPECT_NEAR(t.bary.sum(), 1.0, 1e-12);
    EXPECT_LT((t.bary[0] * a + t.bary[1] * b + t.bary[2] * c - t.point).norm(), 1e-12);
    const double d = (t.point - p).norm();
    for (int i = 0; i <= kSamples; ++i)
      for (int j = 0; i + j <= kSamples; ++j) {
        const double v = double(i) / kSamples, w = double(j) / kSamples;
        const Eigen::Vector3d s = (1 - v - w) * a + v * b + w * c;
        ASSERT_LE(d, (s - p).norm() + 1e-12) << "trial " << trial;
      }
  }
}

TEST(ClosestPointOnTriangle, DegenerateTriangles) {
  const Eigen::Vector3d a(1, 2, 3), p(0, 0, 0);
  const TrianglePoint t = closest_point_on_triangle(p, a, a, a);
  EXPECT_EQ(t.point, a);
  EXPECT_EQ(t.bary, Eigen::Vector3d(1, 0, 0));
  // Collinear vertices: the closest point of the segment they span.
  const TrianglePoint s = closest_point_on_triangle({0.5, 1, 0}, {0, 0, 0}, {1, 0, 0}, {2, 0, 0});
  EXPECT_TRUE(s.point.allFinite());
  EXPECT_NEAR(s.point.x(), 0.5, 1e-15);
  EXPECT_NEAR(s.point.y(), 0.0, 1e-15);
}
