// libblend/merge/stitch.h: stitching a transferred patch into its base gives
// one manifold, consistently oriented mesh with the base's topology.
#include "libblend/merge/stitch.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/analysis/quality.h"
#include "libblend/pipeline/region.h"
#include "libblend/synth/synth.h"
#include "libblend/core/topology.h"
#include "tests/test_support.h"

using namespace blend;
using blend::test::place;

namespace {


Mesh bump_patch(double size, int resolution, double amplitude, double sigma, int count = 3,
                synth::PatchShape shape = synth::PatchShape::square) {
  synth::BumpOptions o;
  o.patch.shape = shape;
  o.patch.size = size;
  o.patch.resolution = resolution;
  o.amplitude = amplitude;
  o.sigma = sigma;
  o.count = count;
  return synth::bump_patch(o).mesh;
}

// What every stitch must give, whatever the base.
void expect_sound(const Mesh& base, const TransferResult& tr, const StitchResult& s,
                  const std::string& label) {
  const QualityReport q = mesh_quality(s.mesh);
  const QualityReport qb = mesh_quality(base, {.self_intersections = false});
  EXPECT_TRUE(q.manifold()) << label;
  EXPECT_EQ(q.boundary_loops, qb.boundary_loops) << label;
  EXPECT_EQ(q.genus, qb.genus) << label;
  EXPECT_EQ(q.components, qb.components) << label;
  EXPECT_EQ(q.isolated_vertices, 0) << label;
  EXPECT_EQ(q.self_intersections, 0) << label;
  EXPECT_EQ(q.degenerate_faces, 0) << label;
  // Counts: kept base faces + patch faces + gap triangles; the annulus has
  // no inner vertices, so its triangles are as many as its boundary vertices.
  EXPECT_EQ(s.gap_triangles, s.hole_boundary_vertices + s.patch_boundary_vertices) << label;
  EXPECT_EQ(static_cast<int>(s.mesh.n_faces()),
            static_cast<int>(base.n_faces()) - s.base_faces_removed +
                static_cast<int>(tr.blended.n_faces()) + s.gap_triangles)
      << label;
  // Vertex order: kept base vertices (base order) then the patch's.
  int kept = 0, last = -1;
  for (int m : s.base_vertex)
    if (m >= 0) {
      EXPECT_EQ(m, last + 1) << label;
      last = m;
      ++kept;
    }
  ASSERT_EQ(s.patch_vertex.size(), tr.blended.n_vertices());
  for (size_t i = 0; i < s.patch_vertex.size(); ++i) EXPECT_EQ(s.patch_vertex[i], kept + static_cast<int>(i));
  EXPECT_EQ(static_cast<int>(s.mesh.n_vertices()), kept + static_cast<int>(tr.blended.n_vertices()));
  // The patch is carried exactly; kept base vertices off the hole's
  // boundary have not moved.
  const auto M = points(s.mesh);
  const auto P = points(tr.blended);
  for (size_t i = 0; i < s.patch_vertex.size(); ++i)
    ASSERT_EQ((M.row(s.patch_vertex[i]) - P.row(static_cast<Eigen::Index>(i))).norm(), 0.0) << label;
  std::vector<char> on_hole(s.mesh.n_vertices(), 0);
  for (const auto f : s.mesh.faces()) {
    if (f.idx() < static_cast<int>(s.mesh.n_faces()) - s.gap_triangles) continue;
    for (const auto v : s.mesh.fv_range(f)) on_hole[static_cast<size_t>(v.idx())] = 1;
  }
  const auto B = points(base);
  for (size_t v = 0; v < s.base_vertex.size(); ++v) {
    const int m = s.base_vertex[v];
    if (m >= 0 && !on_hole[static_cast<size_t>(m)])
      ASSERT_EQ((M.row(m) - B.row(static_cast<Eigen::Index>(v))).norm(), 0.0) << label;
  }
  // Orientation agrees with the base: a closed base keeps its volume sign.
  if (qb.boundary_loops == 0) EXPECT_GT(signed_volume(s.mesh) * signed_volume(base), 0.0) << label;
  // The merged mesh carries the patch exactly.
  EXPECT_EQ(region_distance(s.mesh, tr.blended).hausdorff, 0.0) << label;
  std::printf("%s: %d base faces removed, %d gap triangles, min angle %.1f deg (base %.1f), "
              "%d/%d hole/patch loop vertices\n",
              label.c_str(), s.base_faces_removed, s.gap_triangles, q.min_angle_deg,
              qb.min_angle_deg, s.hole_boundary_vertices, s.patch_boundary_vertices);
}

struct PlaneCase {
  Mesh base;
  TransferResult tr;
};

const PlaneCase& plane_case() {
  static const PlaneCase c = [] {
    PlaneCase p;
    p.base = synth::plane({.size_x = 3, .size_y = 3, .nx = 46, .ny = 46});
    Mesh patch = bump_patch(1.0, 25, 0.06, 0.05);
    auto X = points(patch);
    X.col(0).array() += 0.13;
    X.col(1).array() -= 0.21;
    X.col(2).array() += 0.02;
    p.tr = transfer(patch, p.base);
    return p;
  }();
  return c;
}

}  // namespace

TEST(Stitch, BumpPatchIntoAPlaneIsAHeightFieldOverTheSquare) {
  const auto& [base, tr] = plane_case();
  const StitchResult s = stitch(base, tr);
  expect_sound(base, tr, s, "plane");
  // Every base-side vertex stays in z = 0 (relaxation slides along the
  // plane), and the merged mesh still covers the 3×3 square exactly once:
  // projected areas sum to 9 with no negative (folded) triangle.
  const auto M = points(s.mesh);
  const int n_kept = static_cast<int>(s.mesh.n_vertices() - tr.blended.n_vertices());
  for (int v = 0; v < n_kept; ++v) ASSERT_EQ(M(v, 2), 0.0);
  double signed_sum = 0.0, negative = 0.0;
  const MatX3i F = faces(s.mesh);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector2d a = M.row(F(f, 0)).head<2>(), b = M.row(F(f, 1)).head<2>(),
                          c = M.row(F(f, 2)).head<2>();
    const double area = 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
    signed_sum += area;
    negative += std::min(area, 0.0);
  }
  EXPECT_NEAR(signed_sum, 9.0, 1e-9);
  EXPECT_GT(negative, -1e-12);
}

TEST(Stitch, BandAndRelaxationOptionsDoWhatTheySay) {
  const auto& [base, tr] = plane_case();
  const StitchResult narrow = stitch(base, tr, {.band = 0.0, .relax_iterations = 0});
  const StitchResult wide = stitch(base, tr, {.band = 0.15, .relax_iterations = 0});
  EXPECT_GT(wide.base_faces_removed, narrow.base_faces_removed);
  expect_sound(base, tr, narrow, "plane band 0");
  expect_sound(base, tr, wide, "plane band 0.15");
  // Without relaxation every kept base vertex is where it was; with it some
  // hole-boundary vertices move (along the plane).
  const StitchResult relaxed = stitch(base, tr, {.band = 0.15, .relax_iterations = 5});
  ASSERT_EQ(relaxed.mesh.n_vertices(), wide.mesh.n_vertices());
  const auto B = points(base);
  double moved_wide = 0.0, moved_relaxed = 0.0;
  for (size_t v = 0; v < wide.base_vertex.size(); ++v) {
    if (wide.base_vertex[v] < 0) continue;
    moved_wide = std::max(moved_wide, (points(wide.mesh).row(wide.base_vertex[v]) - B.row(static_cast<Eigen::Index>(v))).norm());
    moved_relaxed = std::max(moved_relaxed, (points(relaxed.mesh).row(relaxed.base_vertex[v]) - B.row(static_cast<Eigen::Index>(v))).norm());
  }
  EXPECT_EQ(moved_wide, 0.0);
  EXPECT_GT(moved_relaxed, 0.0);
  expect_sound(base, tr, relaxed, "plane relaxed");
}

TEST(Stitch, BumpOnTheBladeLeadingEdgeGivesAClosedGenusZeroMesh) {
  // As blend demo: a bump patch of 0.4 chord just off the leading edge at
  // mid-span, facing away from the blade.
  const synth::BladeOptions bo;
  const Mesh blade = synth::blade(bo);
  Mesh patch = bump_patch(0.4 * bo.chord, 33, 0.02 * bo.chord, 0.025 * bo.chord);
  const int k = (bo.n_span - 1) / 2, le = k * bo.n_around + bo.n_around / 2;
  const Eigen::Vector3d n = vertex_normals(blade).row(le).transpose();
  place(patch, points(blade).row(le).transpose(), n, Eigen::Vector3d::UnitZ(), 0.02 * bo.chord);
  const TransferResult tr = transfer(patch, blade);
  const StitchResult s = stitch(blade, tr);
  expect_sound(blade, tr, s, "blade");
  EXPECT_TRUE(mesh_quality(s.mesh).closed());
  EXPECT_EQ(mesh_quality(s.mesh).genus, 0);
}

TEST(Stitch, BumpOnASphereGivesAClosedGenusZeroMesh) {
  const double R = 1.0;
  const Mesh sphere = synth::sphere({.radius = R, .subdivisions = 4});
  Mesh patch = bump_patch(0.8, 25, 0.05, 0.05, 2, synth::PatchShape::disk);
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  place(patch, R * n, n, Eigen::Vector3d::UnitX(), 0.01);
  const TransferResult tr = transfer(patch, sphere);
  const StitchResult s = stitch(sphere, tr);
  expect_sound(sphere, tr, s, "sphere");
  EXPECT_TRUE(mesh_quality(s.mesh).closed());
  // Relaxed hole-boundary vertices stay on the base surface: between the
  // chords' depth and the sphere.
  const auto M = points(s.mesh);
  const int n_kept = static_cast<int>(s.mesh.n_vertices() - tr.blended.n_vertices());
  const double edge = mean_edge_length(sphere);
  for (int v = 0; v < n_kept; ++v) {
    const double r = M.row(v).norm();
    ASSERT_LE(r, R + 1e-12);
    ASSERT_GT(r, R - edge * edge / R);  // sagitta of an edge ≈ ℓ²/(8R), with margin
  }
}

TEST(Stitch, FandiskWithABumpPatchStaysClosedAndManifold) {
  const auto file = test::data_file("fandisk.obj");
  if (!file) GTEST_SKIP() << "fandisk.obj not found";
  const Mesh fandisk = io::read_mesh(*file);
  // A gently curved spot: the vertex whose normals within r deviate least.
  const MatX3 N = vertex_normals(fandisk);
  const double r = 0.5;
  int at = 0;
  double best = 1e9;
  for (int v = 0; v < static_cast<int>(fandisk.n_vertices()); v += 7) {
    const auto d = edge_geodesic_distance(fandisk, {v}, r);
    double dev = 0.0;
    for (size_t u = 0; u < d.size(); ++u)
      if (std::isfinite(d[u])) dev = std::max(dev, 1.0 - N.row(v).dot(N.row(static_cast<Eigen::Index>(u))));
    if (dev < best) best = dev, at = v;
  }
  Mesh patch = bump_patch(0.6, 25, 0.03, 0.035, 2, synth::PatchShape::disk);
  const Eigen::Vector3d n = N.row(at).transpose();
  const Eigen::Vector3d t = std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  place(patch, points(fandisk).row(at).transpose(), n, t, 0.005);
  const TransferResult tr = transfer(patch, fandisk);
  const StitchResult s = stitch(fandisk, tr);
  expect_sound(fandisk, tr, s, "fandisk");
  EXPECT_TRUE(mesh_quality(s.mesh).closed());
}

// ---- errors ------------------------------------------------------------------

TEST(Stitch, PatchWithAHoleIsATopologyError) {
  const auto& [base, tr0] = plane_case();
  TransferResult tr = tr0;
  // Drop one face away from the boundary: the patch's boundary becomes two loops.
  MatX3i F = faces(tr.blended);
  int drop = -1;
  for (const auto f : tr.blended.faces()) {
    bool inner = true;
    for (const auto v : tr.blended.fv_range(f)) inner = inner && !tr.blended.is_boundary(v);
    if (inner) {
      drop = f.idx();
      break;
    }
  }
  ASSERT_GE(drop, 0);
  MatX3i G(F.rows() - 1, 3);
  G << F.topRows(drop), F.bottomRows(F.rows() - drop - 1);
  tr.blended = make_mesh(points(tr.blended), G);
  ASSERT_EQ(boundary_loops(tr.blended).size(), 2u);
  try {
    stitch(base, tr);
    FAIL();
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("single loop"), std::string::npos) << e.what();
  }
}

TEST(Stitch, FootprintReachingTheRegionBoundaryIsAClearError) {
  const auto& [base, tr] = plane_case();
  // The fit's region hugs the patch (fit.footprint_margin = 0.1 of its
  // size): a band of 0.15 reaches its boundary; without growth, an error.
  try {
    stitch(base, tr, {.band = 0.15, .max_region_growths = 0});
    FAIL();
  } catch (const InvalidInput& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("reaches the boundary of the base region of the fit"), std::string::npos) << m;
    EXPECT_NE(m.find("smaller band"), std::string::npos) << m;
  }
  // A band wider than the 3×3 base itself (2 × the patch diagonal) reaches
  // the base's own boundary whatever the region.
  try {
    stitch(base, tr, {.band = 2.0});
    FAIL();
  } catch (const InvalidInput& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("reaches the boundary"), std::string::npos) << m;
    EXPECT_NE(m.find("smaller band"), std::string::npos) << m;
  }
  EXPECT_THROW(stitch(base, tr, {.max_region_growths = -1}), InvalidInput);
}

TEST(Stitch, SelfCrossingPatchLoopIsATriangulationError) {
  const auto& [base, tr0] = plane_case();
  TransferResult tr = tr0;
  // Swap the UV of two far-apart boundary vertices: the loop crosses itself.
  const auto loop = boundary_loops(tr.blended)[0];
  const int a = loop[2], b = loop[loop.size() / 2];
  // (The same in fit.map, through which a grown region's UV is found.)
  tr.fit.aligned_uv.row(a).swap(tr.fit.aligned_uv.row(b));
  std::swap(tr.fit.map.face[static_cast<size_t>(a)], tr.fit.map.face[static_cast<size_t>(b)]);
  tr.fit.map.bary.row(a).swap(tr.fit.map.bary.row(b));
  try {
    stitch(base, tr);
    FAIL();
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("triangulation of the gap failed"), std::string::npos)
        << e.what();
  }
}

TEST(Stitch, BadOptionsAndMismatchedInputsAreInvalidInput) {
  const auto& [base, tr] = plane_case();
  EXPECT_THROW(stitch(base, tr, {.band = -0.1}), InvalidInput);
  EXPECT_THROW(stitch(base, tr, {.band = std::nan("")}), InvalidInput);
  EXPECT_THROW(stitch(base, tr, {.relax_iterations = -1}), InvalidInput);
  EXPECT_THROW(stitch(base, tr, {.relax_step = 0.0}), InvalidInput);
  // Another base than the one of the transfer.
  EXPECT_THROW(stitch(synth::plane({.nx = 5, .ny = 5}), tr), InvalidInput);
  TransferResult short_uv = tr;
  short_uv.fit.aligned_uv.conservativeResize(3, 2);
  EXPECT_THROW(stitch(base, short_uv), InvalidInput);
}
