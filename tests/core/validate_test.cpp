// libblend/core/validate.h: one small mesh built in code per validation case.
#include "libblend/core/validate.h"

#include <gtest/gtest.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <cmath>
#include <limits>

#include "libblend/core/errors.h"
#include "tests/test_support.h"

using namespace blend;
using Faces = std::vector<std::vector<int>>;

namespace {

MatX3 square_points() {
  MatX3 V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  return V;
}

bool mentions(const ValidationReport& r, const std::string& word) {
  for (const auto& p : r.problems())
    if (p.find(word) != std::string::npos) return true;
  return false;
}

// Torus as an n×m grid with wrap-around: genus 1, closed.
std::pair<MatX3, Faces> torus(int n, int m) {
  MatX3 V(n * m, 3);
  Faces F;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      V.row(i * m + j) << (2 + std::cos(v)) * std::cos(u), (2 + std::cos(v)) * std::sin(u),
          std::sin(v);
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m,
                d = i * m + (j + 1) % m;
      F.push_back({a, b, c});
      F.push_back({a, c, d});
    }
  return {V, F};
}

}  // namespace

TEST(Validate, CleanDiskIsOk) {
  const auto r = validate(test::grid(3, 3));
  EXPECT_TRUE(r.ok()) << r.summary();
  EXPECT_EQ(r.vertices, 16);
  EXPECT_EQ(r.faces, 18);
  EXPECT_EQ(r.edges, 33);
  EXPECT_EQ(r.boundary_loops, 1);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.euler_characteristic, 1);
  EXPECT_EQ(r.genus, 0);
  EXPECT_TRUE(r.problems().empty());
}

TEST(Validate, NonTriangleFace) {
  const auto r = validate(square_points(), Faces{{0, 1, 2, 3}});
  EXPECT_EQ(r.non_triangle_faces, 1);
  EXPECT_FALSE(r.manifold());
  EXPECT_TRUE(mentions(r, "non-triangle"));
  EXPECT_THROW(require_valid(r, "patch"), TopologyError);
}

TEST(Validate, NonManifoldEdge) {
  MatX3 V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  const auto r = validate(V, Faces{{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
  EXPECT_EQ(r.non_manifold_edges, 1);
  EXPECT_EQ(r.genus, -1);
  EXPECT_TRUE(mentions(r, "non-manifold edges"));
}

TEST(Validate, NonManifoldVertexBowTie) {
  MatX3 V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  const auto r = validate(V, Faces{{0, 1, 2}, {0, 3, 4}});
  EXPECT_EQ(r.non_manifold_vertices, 1);
  EXPECT_EQ(r.example_non_manifold_vertices, std::vector<int>{0});
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_TRUE(mentions(r, "non-manifold vertices"));
}

TEST(Validate, InconsistentOrientation) {
  const auto r = validate(square_points(), Faces{{0, 1, 2}, {0, 2, 3}});
  EXPECT_EQ(r.inconsistent_edges, 0);
  const auto bad = validate(square_points(), Faces{{0, 1, 2}, {0, 3, 2}});
  EXPECT_EQ(bad.inconsistent_edges, 1);
  EXPECT_FALSE(bad.manifold());
}

TEST(Validate, DegenerateFace) {
  MatX3 V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0;
  const auto r = validate(V, Faces{{0, 1, 3}, {1, 2, 3}, {0, 2, 1}});
  EXPECT_EQ(r.degenerate_faces, 1);
  EXPECT_EQ(r.example_degenerate, std::vector<int>{2});
  EXPECT_TRUE(mentions(r, "degenerate"));
  EXPECT_THROW(require_valid(r, "base"), InvalidInput);
  // Scale-free: a tiny but well-shaped triangle is not degenerate.
  MatX3 W = square_points() * 1e-8;
  EXPECT_EQ(validate(W, Faces{{0, 1, 2}}).degenerate_faces, 0);
}

TEST(Validate, NonFiniteCoordinates) {
  MatX3 V = square_points();
  V(2, 1) = std::numeric_limits<double>::quiet_NaN();
  V(3, 0) = std::numeric_limits<double>::infinity();
  const auto r = validate(V, Faces{{0, 1, 2}, {0, 2, 3}});
  EXPECT_EQ(r.non_finite_vertices, 2);
  EXPECT_TRUE(mentions(r, "NaN/Inf"));
  EXPECT_THROW(require_valid(r, "patch"), InvalidInput);
}

TEST(Validate, IsolatedVertex) {
  MatX3 V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 9, 9, 9;
  const auto r = validate(V, Faces{{0, 1, 2}, {0, 2, 3}});
  EXPECT_EQ(r.isolated_vertices, 1);
  EXPECT_EQ(r.example_isolated, std::vector<int>{4});
  EXPECT_EQ(r.euler_characteristic, 1);  // over referenced vertices
  EXPECT_NO_THROW(require_valid(r, "patch"));
  EXPECT_THROW(require_valid(r, "patch", /*allow_isolated=*/false), InvalidInput);
}

TEST(Validate, InvalidIndices) {
  const auto r = validate(square_points(), Faces{{0, 1, 7}, {0, 0, 2}});
  EXPECT_EQ(r.invalid_faces, 2);
}

TEST(Validate, BoundaryLoopsComponentsAndGenus) {
  const auto closed = validate(test::icosphere(2));
  EXPECT_EQ(closed.boundary_loops, 0);
  EXPECT_EQ(closed.euler_characteristic, 2);
  EXPECT_EQ(closed.genus, 0);
  const auto [TV, TF] = torus(12, 8);
  const auto t = validate(TV, TF);
  EXPECT_TRUE(t.ok()) << t.summary();
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_EQ(t.genus, 1);
  EXPECT_EQ(t.boundary_loops, 0);
  // Two disjoint triangles.
  MatX3 V(6, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0;
  const auto two = validate(V, Faces{{0, 1, 2}, {3, 4, 5}});
  EXPECT_EQ(two.components, 2);
  EXPECT_EQ(two.boundary_loops, 2);
  EXPECT_EQ(two.genus, 0);
}

TEST(Validate, SharedMeshes) {
  struct Expect {
    const char* name;
    int v, f, loops, genus;
  };
  const Expect cases[] = {{"camelhead.off", 11381, 22704, 1, 0},
                          {"bump-domain.obj", 4172, 8058, 1, 0},
                          {"bumpy-cube.obj", 19970, 39936, 0, 0},
                          {"decimated-knight.off", 502, 1000, 0, 0}};
  int found = 0;
  for (const auto& c : cases) {
    const auto path = test::data_file(c.name);
    if (!path) continue;
    ++found;
    Mesh m;
    ASSERT_TRUE(OpenMesh::IO::read_mesh(m, *path)) << *path;
    const auto r = validate(m);
    EXPECT_EQ(r.vertices, c.v) << c.name;
    EXPECT_EQ(r.faces, c.f) << c.name;
    EXPECT_EQ(r.boundary_loops, c.loops) << c.name;
    EXPECT_EQ(r.genus, c.genus) << c.name;
    EXPECT_TRUE(r.manifold()) << c.name << "\n" << r.summary();
  }
  if (found == 0) GTEST_SKIP() << "shared meshes not found (set BLEND_DATA)";
}

TEST(Validate, MeshAndSoupValidatorsAgree) {
  std::vector<Mesh> meshes = {test::grid(5, 4), test::icosphere(2), test::tetrahedron()};
  // A grid with a degenerate (collinear) triangle and an isolated vertex.
  MatX3 V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 7, 7, 7;
  MatX3i F(2, 3);
  F << 0, 1, 3, 0, 2, 1;
  meshes.push_back(make_mesh(V, F));
  for (const auto& m : meshes) {
    std::vector<std::vector<int>> soup;
    for (auto f : m.faces()) {
      std::vector<int> fv;
      for (auto v : m.fv_range(f)) fv.push_back(v.idx());
      soup.push_back(fv);
    }
    const auto a = validate(m);
    const auto b = validate(points(m), soup);
    EXPECT_EQ(a.vertices, b.vertices);
    EXPECT_EQ(a.edges, b.edges);
    EXPECT_EQ(a.boundary_loops, b.boundary_loops);
    EXPECT_EQ(a.components, b.components);
    EXPECT_EQ(a.euler_characteristic, b.euler_characteristic);
    EXPECT_EQ(a.genus, b.genus);
    EXPECT_EQ(a.degenerate_faces, b.degenerate_faces);
    EXPECT_EQ(a.isolated_vertices, b.isolated_vertices);
    EXPECT_EQ(a.non_manifold_vertices, b.non_manifold_vertices);
  }
}
