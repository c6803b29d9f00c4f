// libblend/pipeline/region.h
#include "libblend/pipeline/region.h"

#include <gtest/gtest.h>

#include <cmath>

#include "libblend/core/errors.h"
#include "libblend/synth/synth.h"
#include "libblend/core/validate.h"
#include "tests/test_support.h"

using namespace blend;

TEST(Region, RingsAroundASeedOnAGridIsADisk) {
  const Mesh g = test::grid(20, 20);
  const int center = 10 * 21 + 10;
  const auto r = extract_region(g, {center}, {.method = RegionMethod::Rings, .rings = 3});
  const auto v = validate(r.mesh);
  EXPECT_EQ(v.boundary_loops, 1);
  EXPECT_EQ(v.euler_characteristic, 1);
  EXPECT_EQ(r.mesh.n_vertices(), 37u);  // hexagonal 3-ring: 1 + 6 + 12 + 18
  for (size_t i = 0; i < r.base_vertex.size(); ++i)
    EXPECT_EQ(points(r.mesh).row(i), points(g).row(r.base_vertex[i]));
}

TEST(Region, GeodesicRadiusSelectsADiskOnASphere) {
  const Mesh s = synth::sphere({.radius = 1.0, .subdivisions = 4});
  const auto r = extract_region(s, {0}, {.method = RegionMethod::Geodesic, .radius = 0.8});
  const auto v = validate(r.mesh);
  EXPECT_EQ(v.boundary_loops, 1);
  EXPECT_EQ(v.euler_characteristic, 1);
  // Every region vertex is within the radius of the seed along edges, and
  // hence within it on the sphere too.
  const Eigen::RowVector3d c = points(s).row(0);
  for (size_t i = 0; i < r.base_vertex.size(); ++i) {
    EXPECT_LE(r.seed_distance[i], 0.8 + 1e-12);
    EXPECT_LE(std::acos(std::clamp(points(r.mesh).row(i).dot(c), -1.0, 1.0)), 0.8 + 1e-12);
  }
  EXPECT_FALSE(r.touches_base_boundary);
}

TEST(Region, EnclosedHolesAreFilled) {
  // Seeds on a square loop, grown by one ring: the selection is an annulus
  // whose inner part (rows and columns 5..7) is an enclosed hole.
  const Mesh g = test::grid(12, 12);
  std::vector<int> loop;
  for (int i = 3; i <= 9; ++i) loop.push_back(3 * 13 + i), loop.push_back(9 * 13 + i);
  for (int j = 4; j <= 8; ++j) loop.push_back(j * 13 + 3), loop.push_back(j * 13 + 9);
  // 1 ring around the square loop leaves the interior (rows 5..7) unselected.
  const auto r = extract_region(g, loop, {.method = RegionMethod::Rings, .rings = 1});
  EXPECT_GE(r.holes_filled, 1);
  const auto v = validate(r.mesh);
  EXPECT_EQ(v.boundary_loops, 1);
  EXPECT_EQ(v.euler_characteristic, 1);
  // The centre vertex of the grid is inside the filled region.
  EXPECT_NE(std::find(r.base_vertex.begin(), r.base_vertex.end(), 6 * 13 + 6), r.base_vertex.end());
}

TEST(Region, WholeClosedBaseAndBadSeedsAreRefused) {
  const Mesh s = synth::sphere({.radius = 1.0, .subdivisions = 2});
  EXPECT_THROW(extract_region(s, {0}, {.method = RegionMethod::Rings, .rings = 50}), TopologyError);
  EXPECT_THROW(extract_region(s, {}, {}), InvalidInput);
  EXPECT_THROW(extract_region(s, {100000}, {}), InvalidInput);
  EXPECT_THROW(extract_region(s, {0}, {.method = RegionMethod::Geodesic, .radius = -1}),
               InvalidInput);
}

TEST(Region, RegionWithAHandleIsRefused) {
  // Torus: a ring-grown region that wraps all the way around the tube
  // (but not around the big circle) has genus 0 but two boundary loops, and
  // one wrapping both ways has a handle.
  const int n = 24, m = 8;
  MatX3 V(n * m, 3);
  MatX3i F(2 * n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      V.row(i * m + j) << (3 + std::cos(v)) * std::cos(u), (3 + std::cos(v)) * std::sin(u),
          std::sin(v);
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m,
                d = i * m + (j + 1) % m;
      F.row(2 * (i * m + j)) << a, b, c;
      F.row(2 * (i * m + j) + 1) << a, c, d;
    }
  const Mesh torus = make_mesh(V, F);
  // Seeds all around the tube at i = 0: an annulus (two boundary loops).
  std::vector<int> tube;
  for (int j = 0; j < m; ++j) tube.push_back(j);
  EXPECT_THROW(extract_region(torus, tube, {.method = RegionMethod::Rings, .rings = 1}),
               TopologyError);
  // Seeds around the tube and along the big circle: a handle.
  std::vector<int> both = tube;
  for (int i = 0; i < n; ++i) both.push_back(i * m);
  try {
    extract_region(torus, both, {.method = RegionMethod::Rings, .rings = 1});
    FAIL() << "expected TopologyError";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("handle"), std::string::npos) << e.what();
  }
}

TEST(Region, EdgeGeodesicDistanceOnAGrid) {
  const Mesh g = test::grid(10, 10);
  const auto d = edge_geodesic_distance(g, {0});
  EXPECT_DOUBLE_EQ(d[0], 0.0);
  EXPECT_NEAR(d[10], 1.0, 1e-12);                 // along the x edge
  EXPECT_NEAR(d[120], std::sqrt(2.0), 1e-12);     // along the diagonal edges
  const auto capped = edge_geodesic_distance(g, {0}, 0.5);
  EXPECT_TRUE(std::isinf(capped[10]));
}
