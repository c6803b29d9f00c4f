// libblend/pipeline/fit.h: the thin-plate fitted onto analytic bases.
#include "libblend/pipeline/fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/validate.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

std::string sci(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3e", x);
  return b;
}

// Kabsch: RMS distance between B and the best rigid motion of A.
double rigid_residual(const MatX3& A, const MatX3& B) {
  const Eigen::RowVector3d ca = A.colwise().mean(), cb = B.colwise().mean();
  const MatX3 a = A.rowwise() - ca, b = B.rowwise() - cb;
  const Eigen::Matrix3d H = a.transpose() * b;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  const MatX3 ra = a * R.transpose();
  return std::sqrt((ra - b).rowwise().squaredNorm().mean());
}

// Flat square patch of side s centred at (cx, cy), at height z, tilted by
// `tilt` radians about the x axis.
Mesh flat_patch(int n, double s, double cx, double cy, double z) {
  Mesh m = test::grid(n, n, s, s);
  auto P = points(m);
  P.col(0).array() += cx - s / 2;
  P.col(1).array() += cy - s / 2;
  P.col(2).array() += z;
  return m;
}

}  // namespace

TEST(Fit, FlatPatchOntoAPlaneIsARigidMotion) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 61, .ny = 61});
  const Mesh patch = flat_patch(20, 1.0, 0.1, -0.2, 0.02);
  const auto r = fit_thin_plate(patch, base);
  EXPECT_TRUE(r.map.complete());
  EXPECT_FALSE(r.patch_flipped);
  const double size = bounding_box_diagonal(patch);
  // Every fitted vertex lies on the plane z = 0.
  EXPECT_LT(points(r.fitted).col(2).cwiseAbs().maxCoeff(), 1e-12);
  const double res = rigid_residual(MatX3(points(patch)), MatX3(points(r.fitted)));
  RecordProperty("rigid_residual_over_size", sci(res / size));
  EXPECT_LT(res, 1e-9 * size);
}

TEST(Fit, FlatPatchOntoACylinderLiesOnItAndKeepsEdgeLengths) {
  const double R = 2.0;
  const Mesh base = synth::cylinder({.radius = R, .height = 3.0, .n_around = 256, .n_along = 64});
  // Cylinder axis is z (synth::cylinder); put the patch tangent at x = R.
  Mesh patch = test::grid(24, 24, 1.0, 1.0);
  auto P = points(patch);
  const MatX3 flat = P;
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    P.row(i) << R + 0.01, flat(i, 0) - 0.5, flat(i, 1) + 1.0;
  // Normals of the grid (+z before the move) now point along +x: outward.
  const auto r = fit_thin_plate(patch, base);
  const auto F = points(r.fitted);
  double max_off = 0.0;
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    max_off = std::max(max_off, std::abs(std::hypot(F(i, 0), F(i, 1)) - R));
  // Chordal tessellation error of the base: R (1 − cos(π/256)).
  const double tess = R * (1 - std::cos(M_PI / 256));
  RecordProperty("max_distance_from_cylinder_over_R", sci(max_off / R));
  EXPECT_LE(max_off, 1e-3 * R);
  EXPECT_LE(max_off, tess + 1e-9);
  // Edge lengths: kept to within the tessellation's relative error (the
  // fitted patch follows chords, so arcs shrink by at most ~ (π/256)²/24 ... use
  // a generous but meaningful 0.5%).
  double max_rel = 0.0;
  for (auto e : patch.edges()) {
    const auto h = patch.halfedge_handle(e, 0);
    const int a = patch.from_vertex_handle(h).idx(), b = patch.to_vertex_handle(h).idx();
    const double l0 = (P.row(a) - P.row(b)).norm(), l1 = (F.row(a) - F.row(b)).norm();
    max_rel = std::max(max_rel, std::abs(l1 - l0) / l0);
  }
  RecordProperty("max_edge_length_error", sci(max_rel));
  EXPECT_LT(max_rel, 5e-3);
}

TEST(Fit, FootprintRegionIsSmallerAndAsAccurate) {
  const double R = 2.0;
  const Mesh base = synth::cylinder({.radius = R, .height = 3.0, .n_around = 256, .n_along = 64});
  Mesh patch = test::grid(24, 24, 1.0, 1.0);
  auto P = points(patch);
  const MatX3 flat = P;
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    P.row(i) << R + 0.01, flat(i, 0) - 0.5, flat(i, 1) + 1.0;
  FitOptions refs_only;
  refs_only.footprint_region = false;
  const auto by_refs = fit_thin_plate(patch, base, {}, refs_only);
  const auto by_footprint = fit_thin_plate(patch, base);
  EXPECT_LT(by_footprint.region.mesh.n_vertices(), by_refs.region.mesh.n_vertices());
  const auto A = points(by_refs.fitted), B = points(by_footprint.fitted);
  double max_off = 0.0;
  for (Eigen::Index i = 0; i < B.rows(); ++i)
    max_off = std::max(max_off, std::abs(std::hypot(B(i, 0), B(i, 1)) - R));
  EXPECT_LE(max_off, R * (1 - std::cos(M_PI / 256)) + 1e-9);
  // Both fits place the patch the same way up to the references' snapping.
  EXPECT_LT((A - B).rowwise().norm().maxCoeff(), 0.02);
  RecordProperty("region_vertices_refs", std::to_string(by_refs.region.mesh.n_vertices()));
  RecordProperty("region_vertices_footprint", std::to_string(by_footprint.region.mesh.n_vertices()));
}

TEST(Fit, ReversedPatchIsFlippedAndReported) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 41, .ny = 41});
  const Mesh patch = reversed_faces(flat_patch(12, 1.0, 0.0, 0.0, 0.02));
  const auto r = fit_thin_plate(patch, base);
  EXPECT_TRUE(r.patch_flipped);
  // The fitted thin-plate's normals agree with the base's (+z).
  const MatX3 N = face_normals(r.fitted);
  EXPECT_GT(N.col(2).minCoeff(), 0.99);
}

TEST(Fit, RegionGrowsUntilThePatchFitsAndRingsAreReported) {
  const Mesh base = synth::plane({.size_x = 4, .size_y = 4, .nx = 81, .ny = 81});
  const Mesh patch = flat_patch(16, 1.0, 0.0, 0.0, 0.01);
  FitOptions o;
  o.region.method = RegionMethod::Rings;
  o.region.rings = 2;
  o.max_growths = 10;
  const auto r = fit_thin_plate(patch, base, {}, o);
  EXPECT_GT(r.region_growths, 0);
  EXPECT_GT(r.region_rings, 2);
  EXPECT_TRUE(r.map.complete());
  // Geodesic: a radius deliberately too small (margin −0.6) grows too.
  FitOptions g;
  g.footprint_region = false;
  g.geodesic_margin = -0.6;
  g.max_growths = 10;
  const auto rg = fit_thin_plate(patch, base, {}, g);
  EXPECT_GT(rg.region_growths, 0);
  EXPECT_TRUE(rg.map.complete());
  // Too few growths allowed: CannotFit, saying why growth stopped. Two
  // adjacent references (patch centre (8,8) and (9,8) onto base vertices
  // (0,0) and (0.05,0)) keep the region connected, so the mapping is what
  // falls short.
  o.max_growths = 0;
  const std::vector<Reference> refs = {{8 * 17 + 8, 40 * 81 + 40, -1, {}},
                                       {8 * 17 + 9, 40 * 81 + 41, -1, {}}};
  try {
    fit_thin_plate(patch, base, refs, o);
    FAIL() << "expected CannotFit";
  } catch (const CannotFit& e) {
    EXPECT_NE(std::string(e.what()).find("does not fit"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("max_growths"), std::string::npos) << e.what();
  }
}

TEST(Fit, GrowthFollowsTheOverhangNotAFixedCount) {
  // Radii of 20% of the thin-plate's extent from the references: growing by
  // the overhang reaches a fitting region in one or two steps, where the
  // least factor alone (1.2 per growth) would need at least eight.
  const Mesh base = synth::plane({.size_x = 4, .size_y = 4, .nx = 81, .ny = 81});
  const Mesh patch = flat_patch(16, 1.0, 0.0, 0.0, 0.01);
  FitOptions o;
  o.footprint_region = false;
  o.geodesic_margin = -0.8;
  o.max_growths = 30;
  // The patch's centre and its neighbour onto the base's centre and its.
  const std::vector<Reference> refs = {{8 * 17 + 8, 40 * 81 + 40, -1, {}},
                                       {8 * 17 + 9, 40 * 81 + 41, -1, {}}};
  const auto r = fit_thin_plate(patch, base, refs, o);
  EXPECT_TRUE(r.map.complete());
  EXPECT_GE(r.region_growths, 1);
  EXPECT_LE(r.region_growths, 2);
}

TEST(Fit, PatchLargerThanAnOpenBaseCannotFitAndTheSizeThatFitsDoes) {
  // Base: the square [-0.5, 0.5]²; patch: a 2 × 2 square over it.
  const Mesh base = synth::plane({.size_x = 1, .size_y = 1, .nx = 41, .ny = 41});
  const Mesh big = flat_patch(20, 2.0, 0.0, 0.0, 0.01);
  double fits = 0.0;
  try {
    fit_thin_plate(big, base);
    FAIL() << "expected CannotFit";
  } catch (const CannotFit& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("does not fit"), std::string::npos) << what;
    EXPECT_NE(what.find("would fit"), std::string::npos) << what;
    fits = e.largest_size();
  }
  // The estimate is below the patch's size and at most the largest square
  // that fits (side 1, diagonal √2); a patch of that size does fit.
  const double diag = bounding_box_diagonal(big);
  EXPECT_GT(fits, 0.25 * diag);
  EXPECT_LT(fits, std::sqrt(2.0) + 1e-9);
  const double side = 0.98 * fits / std::sqrt(2.0);
  const auto r = fit_thin_plate(flat_patch(20, side, 0.0, 0.0, 0.01), base);
  EXPECT_TRUE(r.map.complete());
  // With project_outside the big patch's few outside vertices may snap onto
  // the rim instead; a 2 × 2 patch has far more than 1% outside.
  FitOptions snap;
  snap.project_outside = 0.01;
  EXPECT_THROW(fit_thin_plate(big, base, {}, snap), CannotFit);
  const Mesh slightly = flat_patch(40, 1.02, 0.0, 0.0, 0.01);
  snap.project_outside = 0.2;
  const auto s = fit_thin_plate(slightly, base, {}, snap);
  EXPECT_GT(s.projected_outside, 0);
  EXPECT_TRUE(s.map.complete());
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("snapped onto its rim"), std::string::npos);
  // Snapped vertices lie on the base, inside its square.
  EXPECT_LT(points(s.fitted).cwiseAbs().leftCols(2).maxCoeff(), 0.5 + 1e-9);
  EXPECT_LT(points(s.fitted).col(2).cwiseAbs().maxCoeff(), 1e-12);
}

namespace {

// Torus of major radius R and tube radius r, nu × nv vertices, outward normals.
Mesh torus(double R, double r, int nu, int nv) {
  MatX3 V(nu * nv, 3);
  MatX3i F(2 * nu * nv, 3);
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      V.row(i * nv + j) << (R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u),
          r * std::sin(v);
      const int a = i * nv + j, b = ((i + 1) % nu) * nv + j, c = ((i + 1) % nu) * nv + (j + 1) % nv,
                d = i * nv + (j + 1) % nv;
      F.row(2 * a) << a, b, c;
      F.row(2 * a + 1) << a, c, d;
    }
  return make_mesh(V, F);
}

}  // namespace

TEST(Fit, OnABaseWithAHandleTheRegionStaysADisk) {
  const Mesh base = torus(1.0, 0.35, 96, 32);
  // A small patch on the outer equator fits in a disk.
  Mesh small = flat_patch(16, 0.5, 0.0, 0.0, 0.0);
  test::place(small, Eigen::Vector3d(1.35, 0, 0), Eigen::Vector3d(1, 0, 0),
              Eigen::Vector3d(0, 1, 0), 0.01);
  const auto r = fit_thin_plate(small, base);
  EXPECT_TRUE(r.map.complete());
  const auto v = validate(r.region.mesh);
  EXPECT_EQ(v.boundary_loops, 1);
  EXPECT_EQ(v.euler_characteristic, 1);
  // One wider than the tube's circumference (2π · 0.35 ≈ 2.2) wraps around
  // it: no disk holds it, and the error says so instead of "not a disk".
  Mesh wide = flat_patch(40, 3.0, 0.0, 0.0, 0.0);
  test::place(wide, Eigen::Vector3d(1.35, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 1),
              0.01);
  try {
    fit_thin_plate(wide, base);
    FAIL() << "expected CannotFit";
  } catch (const CannotFit& e) {
    EXPECT_NE(std::string(e.what()).find("does not fit"), std::string::npos) << e.what();
  }
}

TEST(Fit, CoarseBaseFitsWithoutCoincidentReferences) {
  // A fine patch (900 vertices) over a 42-vertex sphere of radius 1: the
  // paper's closest vertex pairs all land on the vertex under the patch and
  // leave the rotation undetermined; surface references do not.
  const Mesh base = test::icosphere(1);
  Mesh patch = flat_patch(30, 0.3, 0.0, 0.0, 0.0);
  const Eigen::Vector3d top = points(base).row(0).transpose();  // a base vertex
  test::place(patch, top, top.normalized(), Eigen::Vector3d(1, 0, 0), 0.01);
  FitOptions paper;
  paper.auto_references.strategy = ReferenceStrategy::closest;
  EXPECT_THROW(fit_thin_plate(patch, base, {}, paper), SolverError);
  const auto r = fit_thin_plate(patch, base);
  EXPECT_TRUE(r.map.complete());
  EXPECT_GT(r.reference_spread.rms, 0.1 * 0.3);
  EXPECT_GT(r.reference_spread.aspect, 0.5);
}

TEST(Fit, ErrorsNameTheirStage) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 31, .ny = 31});
  const Mesh patch = flat_patch(10, 1.0, 0.0, 0.0, 0.01);
  try {
    fit_thin_plate(patch, base, {{0, 5, -1, {}}});
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("placement:"), std::string::npos) << e.what();
  }
  // References whose seeds cannot be joined within the allowed growths.
  FitOptions rings;
  rings.region.method = RegionMethod::Rings;
  rings.region.rings = 1;
  rings.max_growths = 0;
  try {
    fit_thin_plate(patch, base, {{0, 0, -1, {}}, {10, 30, -1, {}}}, rings);
    FAIL();
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("not connected"), std::string::npos) << e.what();
  }
  // A thin-plate that is no disk (an open tube) with references the region
  // cannot join: the flattening runs beside the region steps, and its error
  // still comes first, as it does when the steps run in order.
  const Mesh tube = synth::cylinder({.radius = 0.2, .height = 0.5, .n_around = 16, .n_along = 6});
  try {
    fit_thin_plate(tube, base, {{0, 0, -1, {}}, {90, 30, -1, {}}}, rings);
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("parameterize (patch)"), std::string::npos) << e.what();
  }
  // Coincident references: the rotation is undetermined.
  try {
    fit_thin_plate(patch, base, {{0, 5, -1, {}}, {1, 5, -1, {}}});
    FAIL();
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("align:"), std::string::npos) << e.what();
  }
}
