// libblend/core/topology.h
#include "libblend/core/topology.h"

#include <gtest/gtest.h>

#include "libblend/core/errors.h"
#include "tests/test_support.h"

using namespace blend;

TEST(Topology, BoundaryLoopOfAGridIsOrderedAndComplete) {
  const Mesh m = test::grid(4, 3);
  const auto loops = boundary_loops(m);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].size(), 2u * (4 + 3));
  EXPECT_EQ(loops[0].front(), 0);
  // Consecutive loop vertices are mesh neighbours.
  for (size_t i = 0; i < loops[0].size(); ++i) {
    const int a = loops[0][i], b = loops[0][(i + 1) % loops[0].size()];
    EXPECT_TRUE(m.find_halfedge(VH(a), VH(b)).is_valid()) << a << "-" << b;
  }
}

TEST(Topology, ClosedMeshHasNoBoundaryAndAnnulusHasTwo) {
  EXPECT_TRUE(boundary_loops(test::icosphere(1)).empty());
  // Annulus: a 6×6 grid with its central 2×2 cells removed.
  Mesh m = test::grid(6, 6);
  m.request_face_status();
  for (auto f : m.faces()) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (auto v : m.fv_range(f)) c += Eigen::Vector3d(m.point(v)[0], m.point(v)[1], 0) / 3;
    if (std::abs(c[0] - 0.5) < 1.0 / 6 && std::abs(c[1] - 0.5) < 1.0 / 6) m.delete_face(f, false);
  }
  m.garbage_collection();
  const auto loops = boundary_loops(m);
  ASSERT_EQ(loops.size(), 2u);
  EXPECT_EQ(loops[0].size(), 24u);
  EXPECT_EQ(loops[1].size(), 8u);
}

TEST(Topology, KRingGrowsByHops) {
  const Mesh m = test::grid(10, 10);
  const int center = 5 * 11 + 5;
  EXPECT_EQ(k_ring(m, {center}, 0), std::vector<int>{center});
  // Grid triangulated with one diagonal direction: the 1-ring has 6 neighbours.
  EXPECT_EQ(k_ring(m, {center}, 1).size(), 7u);
  EXPECT_EQ(k_ring(m, {center}, 2).size(), 19u);
  EXPECT_EQ(k_ring(m, {center}, 100).size(), m.n_vertices());
  const auto d = ring_distance(m, {0});
  EXPECT_EQ(d[0], 0);
  EXPECT_EQ(d[120], 10);  // opposite corner along the diagonal direction
  EXPECT_THROW(k_ring(m, {-1}, 1), InvalidInput);
  EXPECT_THROW(k_ring(m, {center}, -1), InvalidInput);
}

TEST(Topology, ConnectedComponentsOfMeshAndOfMask) {
  // Two disjoint triangles.
  MatX3 V(6, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0;
  MatX3i F(2, 3);
  F << 0, 1, 2, 3, 4, 5;
  const Mesh two = make_mesh(V, F);
  const auto c = connected_components(two);
  EXPECT_EQ(c.count, 2);
  EXPECT_EQ(c.label, (std::vector<int>{0, 0, 0, 1, 1, 1}));
  // A mask selecting the first and last column of a grid: two components.
  const Mesh g = test::grid(5, 5);
  std::vector<std::uint8_t> mask(g.n_vertices(), 0);
  for (int j = 0; j <= 5; ++j) mask[j * 6] = mask[j * 6 + 5] = 1;
  const auto cm = connected_components(g, mask);
  EXPECT_EQ(cm.count, 2);
  EXPECT_EQ(cm.label[1], -1);
  const auto members = cm.members();
  EXPECT_EQ(members[0].size(), 6u);
  EXPECT_EQ(members[1].size(), 6u);
  EXPECT_THROW(connected_components(g, std::vector<std::uint8_t>(3, 1)), InvalidInput);
}
