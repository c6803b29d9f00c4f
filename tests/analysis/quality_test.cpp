// libblend/analysis/quality.h: the mesh-quality report and the surface distance on
// meshes whose answers are known analytically.
#include "libblend/analysis/quality.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>

#include "libblend/core/errors.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

// Triangular lattice of equilateral triangles with side `a`: rows of n
// vertices, each row shifted by a/2.
Mesh equilateral_grid(int n, int rows, double a = 1.0) {
  MatX3 V(n * rows, 3);
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < n; ++i)
      V.row(j * n + i) << a * (i + 0.5 * (j % 2)), a * j * std::sqrt(3.0) / 2, 0.0;
  std::vector<Eigen::Vector3i> F;
  for (int j = 0; j + 1 < rows; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a0 = j * n + i, a1 = a0 + 1, b0 = a0 + n, b1 = b0 + 1;
      if (j % 2 == 0) {
        F.emplace_back(a0, a1, b0);
        F.emplace_back(a1, b1, b0);
      } else {
        F.emplace_back(a0, b1, b0);
        F.emplace_back(a0, a1, b1);
      }
    }
  MatX3i FM(static_cast<Eigen::Index>(F.size()), 3);
  for (size_t f = 0; f < F.size(); ++f) FM.row(static_cast<Eigen::Index>(f)) = F[f].transpose();
  return make_mesh(V, FM);
}

// Torus with n × m quads split into triangles: genus 1.
Mesh torus(int n, int m, double R = 2.0, double r = 0.7) {
  MatX3 V(n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      V.row(i * m + j) << (R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u),
          r * std::sin(v);
    }
  MatX3i F(2 * n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m,
                d = i * m + (j + 1) % m;
      F.row(2 * (i * m + j)) << a, b, c;
      F.row(2 * (i * m + j) + 1) << a, c, d;
    }
  return make_mesh(V, F);
}

// Two copies of a mesh, the second translated by t.
Mesh two_copies(const Mesh& m, const Eigen::Vector3d& t) {
  const MatX3 X = points(m);
  const MatX3i F = faces(m);
  MatX3 V(2 * X.rows(), 3);
  V << X, X.rowwise() + t.transpose();
  MatX3i G(2 * F.rows(), 3);
  G << F, F.array() + static_cast<int>(X.rows());
  return make_mesh(V, G);
}

Mesh from_lists(const MatX3& V, const MatX3i& F) { return make_mesh(V, F); }

}  // namespace

TEST(Quality, EquilateralGridHasSixtyDegreeAnglesAndUnitAspect) {
  const Mesh m = equilateral_grid(9, 7, 0.3);
  const QualityReport q = mesh_quality(m);
  EXPECT_EQ(q.vertices, 63);
  EXPECT_EQ(q.faces, 2 * 8 * 6);
  EXPECT_NEAR(q.min_angle_deg, 60.0, 1e-9);
  EXPECT_NEAR(q.mean_angle_deg, 60.0, 1e-9);
  EXPECT_NEAR(q.aspect_p50, 1.0, 1e-9);
  EXPECT_NEAR(q.aspect_max, 1.0, 1e-9);
  EXPECT_EQ(q.share_below_10deg, 0.0);
  EXPECT_EQ(q.share_above_150deg, 0.0);
  EXPECT_EQ(q.degenerate_faces, 0);
  EXPECT_EQ(q.flipped_faces, 0);
  EXPECT_EQ(q.boundary_loops, 1);
  EXPECT_EQ(q.genus, 0);
  EXPECT_EQ(q.components, 1);
  EXPECT_EQ(q.self_intersections, 0);
  EXPECT_TRUE(q.manifold());
  EXPECT_FALSE(q.closed());
}

TEST(Quality, RightIsoscelesGridAspectAndAngles) {
  // Every triangle has sides 1, 1, √2 (scaled): angles 45, 45, 90, aspect
  // √2 / (2√3 r) with inradius r = 2A / perimeter = 1 / (2 + √2).
  const Mesh m = test::grid(5, 4, 5.0 * 0.2, 4.0 * 0.2);
  const QualityReport q = mesh_quality(m);
  const double aspect = (std::sqrt(2.0) + 1.0) / std::sqrt(3.0);
  EXPECT_NEAR(q.min_angle_deg, 45.0, 1e-9);
  EXPECT_NEAR(q.mean_angle_deg, 60.0, 1e-9);
  EXPECT_NEAR(q.aspect_p50, aspect, 1e-9);
  EXPECT_NEAR(q.aspect_p99, aspect, 1e-9);
  EXPECT_NEAR(q.aspect_max, aspect, 1e-9);
}

TEST(Quality, SliverObtuseAndDegenerateFacesAreCounted) {
  // Face 0: equilateral. Face 1: isosceles with apex angle 5° (a sliver).
  // Face 2: obtuse, apex 156° (base angles 12°). Face 3: collinear (degenerate). Separate
  // vertices per face, so no face has a neighbour.
  const double s5 = std::tan(2.5 * M_PI / 180), t156 = std::tan(12.0 * M_PI / 180);
  MatX3 V(12, 3);
  V << 0, 0, 0, 1, 0, 0, 0.5, std::sqrt(3.0) / 2, 0,   //
      0, -s5, 1, 0, s5, 1, 1, 0, 1,                   // apex at (1,0,1): angle 5°
      0, 0, 2, 2, 0, 2, 1, t156, 2,                   // apex at (1, tan 12°): angle 156°
      0, 0, 3, 1, 0, 3, 2, 0, 3;                      // collinear
  MatX3i F(4, 3);
  F << 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11;
  // make_mesh accepts the collinear face (it is not a topological problem).
  const QualityReport q = mesh_quality(from_lists(V, F));
  EXPECT_EQ(q.degenerate_faces, 1);
  EXPECT_NEAR(q.min_angle_deg, 5.0, 1e-9);  // the sliver's apex
  EXPECT_NEAR(q.share_below_10deg, 1.0 / 3.0, 1e-12);  // of the 3 non-degenerate faces
  EXPECT_NEAR(q.share_above_150deg, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(q.mean_angle_deg, 60.0, 1e-9);
  EXPECT_EQ(q.components, 4);
  EXPECT_EQ(q.boundary_loops, 4);
}

TEST(Quality, AFaceFoldedOverItsNeighboursIsFlipped) {
  // A hexagon fan around a centre vertex; the centre is pushed across the
  // edge (r5, r0) only, so exactly the face (c, r5, r0) turns over.
  MatX3 V(7, 3);
  const Eigen::Vector2d dir(std::cos(-M_PI / 6), std::sin(-M_PI / 6));
  V.row(0) << 0.95 * dir.x(), 0.95 * dir.y(), 0;  // beyond the edge at distance cos 30° = 0.866
  for (int i = 0; i < 6; ++i) V.row(1 + i) << std::cos(i * M_PI / 3), std::sin(i * M_PI / 3), 0;
  MatX3i F(6, 3);
  for (int i = 0; i < 6; ++i) F.row(i) << 0, 1 + i, 1 + (i + 1) % 6;
  const QualityReport q = mesh_quality(from_lists(V, F));
  EXPECT_EQ(q.flipped_faces, 1);
  EXPECT_EQ(q.degenerate_faces, 0);
  // The same fan with the centre at the origin: nothing flipped.
  V.row(0).setZero();
  EXPECT_EQ(mesh_quality(from_lists(V, F)).flipped_faces, 0);
}

TEST(Quality, ClosedIcosphereIsGenusZeroWithoutBoundary) {
  const Mesh m = test::icosphere(3);
  const QualityReport q = mesh_quality(m);
  EXPECT_EQ(q.boundary_loops, 0);
  EXPECT_EQ(q.genus, 0);
  EXPECT_EQ(q.components, 1);
  EXPECT_EQ(q.euler_characteristic, 2);
  EXPECT_EQ(q.flipped_faces, 0);
  EXPECT_EQ(q.self_intersections, 0);
  EXPECT_TRUE(q.closed());
  EXPECT_TRUE(q.manifold());
}

TEST(Quality, TetrahedronIsNotFlippedDespiteItsSharpEdges) {
  // Neighbouring normals of a regular tetrahedron are 109.5° apart.
  const QualityReport q = mesh_quality(test::tetrahedron());
  EXPECT_EQ(q.flipped_faces, 0);
  EXPECT_NEAR(q.min_angle_deg, 60.0, 1e-9);
  EXPECT_EQ(q.genus, 0);
  EXPECT_TRUE(q.closed());
}

TEST(Quality, TorusHasGenusOne) {
  const QualityReport q = mesh_quality(torus(24, 12));
  EXPECT_EQ(q.genus, 1);
  EXPECT_EQ(q.euler_characteristic, 0);
  EXPECT_EQ(q.boundary_loops, 0);
  EXPECT_EQ(q.self_intersections, 0);
  EXPECT_TRUE(q.closed());
}

TEST(Quality, IntersectingTetrahedraSelfIntersect) {
  const Mesh tet = test::tetrahedron();
  const auto X = points(tet);
  const double edge = (X.row(0) - X.row(1)).norm();
  // Shifted by a third of an edge: the two solids overlap.
  const QualityReport q = mesh_quality(two_copies(tet, Eigen::Vector3d(edge / 3, 0.05 * edge, 0)));
  EXPECT_GT(q.self_intersections, 0);
  EXPECT_EQ(q.components, 2);
  EXPECT_EQ(q.genus, 0);
  // Far apart: none.
  const QualityReport apart = mesh_quality(two_copies(tet, Eigen::Vector3d(3 * edge, 0, 0)));
  EXPECT_EQ(apart.self_intersections, 0);
  EXPECT_EQ(apart.components, 2);
  // Not computed on request.
  EXPECT_EQ(mesh_quality(tet, {.self_intersections = false}).self_intersections, -1);
}

TEST(Quality, BowTieVertexIsNonManifold) {
  MatX3 V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  MatX3i F(2, 3);
  F << 0, 1, 2, 0, 3, 4;
  const QualityReport q = mesh_quality(from_lists(V, F));
  EXPECT_EQ(q.non_manifold_vertices, 1);
  EXPECT_FALSE(q.manifold());
}

TEST(Quality, HausdorffToAShiftedCopyIsTheShift) {
  const Mesh a = test::grid(10, 10);
  Mesh b = a;
  const double d = 0.037;
  points(b).col(2).array() += d;
  const SurfaceDistance s = surface_distance(a, b);
  EXPECT_NEAR(s.hausdorff, d, 1e-12);
  EXPECT_NEAR(s.rms, d, 1e-12);
  EXPECT_NEAR(s.mean, d, 1e-12);
  // An in-plane shift by less than the grid: every vertex of one lies on the
  // other's plane except near the borders, so the mean is below the shift
  // and the largest distance is the shift itself (corner vertices).
  Mesh c = a;
  points(c).col(0).array() += 0.05;
  const SurfaceDistance t = surface_distance(a, c);
  EXPECT_NEAR(t.hausdorff, 0.05, 1e-12);
  EXPECT_LT(t.mean, 0.05);
  EXPECT_NEAR(surface_distance(a, a).hausdorff, 0.0, 1e-15);
}

TEST(Quality, SphereToItsFinerSubdivisionIsWithinTheSagitta) {
  // Vertices of both lie on the unit sphere. A point of the sphere over a
  // coarse face (circumradius ρ) is at most 1 − √(1 − ρ²) from it, and the
  // fine faces are closer to the sphere than the coarse ones.
  const Mesh coarse = test::icosphere(2), fine = test::icosphere(4);
  const MatX3i F = faces(coarse);
  const auto X = points(coarse);
  double rho = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = X.row(F(f, 0)), b = X.row(F(f, 1)), c = X.row(F(f, 2));
    const double la = (b - c).norm(), lb = (c - a).norm(), lc = (a - b).norm();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    rho = std::max(rho, la * lb * lc / (4 * area));
  }
  const double sagitta = 1.0 - std::sqrt(1.0 - rho * rho);
  const SurfaceDistance s = surface_distance(coarse, fine);
  EXPECT_GT(s.hausdorff, 0.1 * sagitta);
  EXPECT_LE(s.hausdorff, sagitta + 1e-12);
  EXPECT_LE(s.rms, s.hausdorff);
  EXPECT_LE(s.mean, s.rms);
}

TEST(Quality, RegionDistanceMeasuresOnlyThePartOverThePatch) {
  // A 2×2 plane and a 1×1 patch d above its middle: the symmetric distance
  // sees the far corners of the plane, the region distance only d.
  const Mesh plane = test::grid(20, 20, 2.0, 2.0);
  Mesh patch = test::grid(10, 10, 1.0, 1.0);
  const double d = 0.02;
  points(patch).col(0).array() += 0.5;
  points(patch).col(1).array() += 0.5;
  points(patch).col(2).array() += d;
  const SurfaceDistance r = region_distance(plane, patch);
  EXPECT_NEAR(r.hausdorff, d, 1e-12);
  EXPECT_NEAR(r.rms, d, 1e-12);
  EXPECT_EQ(r.samples, 121 + 81);  // patch vertices + plane vertices strictly inside its footprint
  EXPECT_NEAR(surface_distance(plane, patch).hausdorff, std::hypot(0.5 * std::sqrt(2.0), d), 1e-12);
}

TEST(Quality, BadInputIsAClearError) {
  Mesh empty;
  EXPECT_THROW(surface_distance(empty, test::triangle()), InvalidInput);
  Mesh nan = test::triangle();
  points(nan)(0, 0) = std::nan("");
  EXPECT_THROW(mesh_quality(nan), InvalidInput);
  EXPECT_THROW(surface_distance(test::triangle(), nan), InvalidInput);
  EXPECT_THROW(mesh_quality(test::triangle(), {.degenerate_tolerance = -1}), InvalidInput);
}
