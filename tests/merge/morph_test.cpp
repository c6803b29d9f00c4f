// Morphing the base onto the blended patch (libblend/merge/morph.h).
//
// Analytic cases build the transfer's fields by hand (a plane base whose
// region UV is its own (x, y), a Gaussian bump whose aligned UV is its own
// (x, y)), so the expected morph is known exactly; one case runs the whole
// transfer onto a closed cylinder.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/merge/morph.h"
#include "libblend/synth/synth.h"
#include "libblend/pipeline/transfer.h"
#include "libblend/core/validate.h"

using namespace blend;

namespace {

constexpr double kA = 0.05;      // bump amplitude
constexpr double kSigma = 0.08;  // bump σ
const Eigen::Vector2d kCentre(0.25, 0.25);

// The base region: the base faces whose three vertices lie in [lo, hi]².
Region box_region(const Mesh& base, double lo, double hi) {
  Region reg;
  std::vector<int> local(base.n_vertices(), -1);
  std::vector<Eigen::Vector3i> tris;
  for (auto f : base.faces()) {
    bool in = true;
    for (auto v : base.fv_range(f)) {
      const auto& p = base.point(v);
      const double eps = 1e-9;  // grid coordinates carry round-off
      in = in && p[0] >= lo - eps && p[0] <= hi + eps && p[1] >= lo - eps && p[1] <= hi + eps;
    }
    if (!in) continue;
    Eigen::Vector3i t;
    int k = 0;
    for (auto v : base.fv_range(f)) {
      if (local[v.idx()] < 0) {
        local[v.idx()] = static_cast<int>(reg.base_vertex.size());
        reg.base_vertex.push_back(v.idx());
      }
      t[k++] = local[v.idx()];
    }
    tris.push_back(t);
    reg.base_face.push_back(f.idx());
  }
  MatX3 V(reg.base_vertex.size(), 3);
  for (size_t i = 0; i < reg.base_vertex.size(); ++i) {
    const auto& p = base.point(VH(reg.base_vertex[i]));
    V.row(static_cast<Eigen::Index>(i)) << p[0], p[1], p[2];
  }
  MatX3i F(tris.size(), 3);
  for (size_t i = 0; i < tris.size(); ++i) F.row(static_cast<Eigen::Index>(i)) = tris[i].transpose();
  reg.mesh = make_mesh(V, F);
  return reg;
}

// A hand-built transfer: base = plane 3×3 with spacing 0.1 (vertices at
// multiples of 0.1, so the bump centre (0.25, 0.25) is a cell centre);
// P′ = a 33×33 grid on [lo, lo + size]² (spacing size/32) lifted by
// amplitude·exp(−|xy − c|²/2σ²); region = base faces in [−0.6, 1.1]²; UVs
// = (x, y).
TransferResult plane_transfer(const Mesh& base, double amplitude, double lo = -0.25,
                              double size = 1.0, double region_lo = -0.6, double region_hi = 1.1) {
  TransferResult t;
  Mesh patch = synth::plane({.size_x = size, .size_y = size, .nx = 33, .ny = 33});
  auto X = points(patch);
  X.col(0).array() += lo + size / 2;
  X.col(1).array() += lo + size / 2;
  t.fit.fitted = patch;
  t.fit.aligned_uv = X.leftCols(2);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const Eigen::Vector2d d = X.row(i).head<2>().transpose() - kCentre;
    X(i, 2) = amplitude * std::exp(-d.squaredNorm() / (2 * kSigma * kSigma));
  }
  t.blended = patch;
  t.fit.region = box_region(base, region_lo, region_hi);
  t.fit.region_uv.uv = points(t.fit.region.mesh).leftCols(2);
  return t;
}

Mesh plane_base() { return synth::plane({.size_x = 3, .size_y = 3, .nx = 31, .ny = 31}); }

template <typename Fn>
std::string error_of(Fn&& fn) {
  try {
    fn();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "no InvalidInput";
}

}  // namespace

// A flat P′ lying on the plane: every moved vertex lands where it was.
TEST(Morph, FlatPatchOnAPlaneLeavesThePlane) {
  const Mesh base = plane_base();
  const TransferResult t = plane_transfer(base, 0.0);
  for (double e : {0.0, 1.0 / 32}) {
    const MorphResult r = morph(base, t, {.refine_edge = e});
    EXPECT_FALSE(r.moved.empty());
    for (auto v : r.mesh.vertices())
      EXPECT_LE(std::abs(r.mesh.point(v)[2]), 1e-15) << "vertex " << v.idx();
    for (int v = 0; v < static_cast<int>(base.n_vertices()); ++v)
      EXPECT_LE((r.mesh.point(VH(v)) - base.point(VH(v))).norm(), 1e-12) << v;
    EXPECT_EQ(r.flipped_faces, 0);
  }
}

// Without refinement the base keeps its vertices and connectivity; the
// moved vertices are exactly the 10×10 base vertices inside the footprint
// [−0.25, 0.75]², each at P′'s (piecewise-linear) height above it, and
// every other vertex is untouched. The apex is lost: the morphed surface is
// a piecewise-linear interpolant of base-vertex heights, all ≤ the Gaussian
// at the apex's nearest base vertex (distance d = 0.05·√2), so the apex of
// P′ is at least A·(1 − exp(−d²/2σ²)) = 0.323·A away from it. With
// refinement to the patch spacing h = 1/32, interpolating the Gaussian
// (|f''| ≤ A/σ²) on P′'s right triangles (circumradius² = h²/2) and then on
// the refined base's (circumradius² ≤ h²/4) is off by at most
// A·h²/(4σ²) + A·h²/(8σ²) + A·h²/(4σ²) = 0.095·A (P′ vs f, morph vs f, and
// the P′ error the morph interpolates): within 10% of the feature height.
TEST(Morph, RefinementRecoversTheBumpThatTheCoarseBaseLoses) {
  const Mesh base = plane_base();
  const TransferResult t = plane_transfer(base, kA);
  const double d = 0.05 * std::sqrt(2.0);
  const double coarse_max = kA * std::exp(-d * d / (2 * kSigma * kSigma));

  const MorphResult coarse = morph(base, t);
  ASSERT_EQ(coarse.mesh.n_vertices(), base.n_vertices());
  ASSERT_EQ(coarse.mesh.n_faces(), base.n_faces());
  EXPECT_EQ(coarse.vertices_added, 0);
  EXPECT_EQ(coarse.moved.size(), 100u);
  double zmax = 0.0;
  std::vector<char> moved(base.n_vertices(), 0);
  for (int v : coarse.moved) moved[v] = 1;
  for (auto v : coarse.mesh.vertices()) {
    const auto& p = coarse.mesh.point(v);
    const auto& q = base.point(v);
    zmax = std::max(zmax, p[2]);
    const bool inside = q[0] > -0.25 && q[0] < 0.75 && q[1] > -0.25 && q[1] < 0.75;
    EXPECT_EQ(moved[v.idx()] != 0, inside) << v.idx();
    EXPECT_EQ(p[0], q[0]);
    EXPECT_EQ(p[1], q[1]);
    if (!inside) EXPECT_EQ(p[2], 0.0);
  }
  EXPECT_LE(zmax, coarse_max + 1e-12);
  const MorphDeviation dc = morph_deviation(base, t, coarse);
  EXPECT_NEAR(dc.feature_height, kA, 1e-12);  // the apex is a patch vertex
  EXPECT_GE(dc.patch_to_mesh, kA - coarse_max - 1e-12);

  const double h = refine_edge_for(t);
  // 33×33 grid: 2112 axis edges of 1/32, 1024 diagonals of √2/32.
  EXPECT_NEAR(h, (2112.0 + 1024.0 * std::sqrt(2.0)) / 3136.0 / 32.0, 1e-12);
  const MorphResult fine = morph(base, t, {.refine_edge = 1.0 / 32});
  EXPECT_GT(fine.vertices_added, 0);
  EXPECT_EQ(fine.mesh.n_vertices(), base.n_vertices() + fine.vertices_added);
  EXPECT_EQ(fine.faces_added, 2 * fine.vertices_added);  // interior edge splits: +1 V, +2 F
  EXPECT_LE(fine.max_footprint_edge, 1.0 / 32 + 1e-15);
  const MorphDeviation df = morph_deviation(base, t, fine);
  std::printf("plane: Hausdorff / feature height: no refinement %.4f, refine 1/32 %.4f "
              "(%d vertices added)\n",
              dc.relative(), df.relative(), fine.vertices_added);
  RecordProperty("hausdorff_relative_coarse", std::to_string(dc.relative()));
  RecordProperty("hausdorff_relative_refined", std::to_string(df.relative()));
  EXPECT_LE(df.hausdorff, 0.1 * kA);
  EXPECT_LT(df.hausdorff, dc.hausdorff / 3);
  const auto rep = validate(fine.mesh);
  EXPECT_TRUE(rep.ok()) << rep.summary();
  EXPECT_EQ(rep.boundary_loops, 1);
  EXPECT_EQ(rep.euler_characteristic, 1);
  EXPECT_EQ(fine.flipped_faces, 0);
}

// The whole transfer of a bump patch onto a closed (capped) cylinder: the
// morphed base stays closed, manifold and finite; refinement at the patch's
// edge length reproduces P′ within 10% of the feature height, far better
// than the unrefined base (coarser than the patch by 3×).
TEST(Morph, BumpOnAClosedCylinderThroughTheTransfer) {
  const Mesh base =
      synth::cylinder({.radius = 1.0, .height = 3.0, .n_around = 64, .n_along = 32, .capped = true});
  synth::BumpOptions bo;
  bo.patch.resolution = 33;
  bo.count = 1;
  bo.amplitude = kA;
  bo.sigma = kSigma;
  synth::Patch p = synth::bump_patch(bo);
  auto X = points(p.mesh);
  const MatX3 flat = X;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double z = p.feature_mask[static_cast<size_t>(i)] ? flat(i, 2) : 0.0;
    X.row(i) << 1.01 + z, flat(i, 0), 1.5 + flat(i, 1);  // tangent at (1, 0, 1.5), normal +x
  }
  const TransferResult t = transfer(p.mesh, base);

  const MorphResult coarse = morph(base, t);
  EXPECT_EQ(coarse.mesh.n_vertices(), base.n_vertices());
  EXPECT_EQ(coarse.mesh.n_faces(), base.n_faces());
  EXPECT_FALSE(coarse.moved.empty());
  EXPECT_TRUE(points(coarse.mesh).allFinite());
  const auto rc = validate(coarse.mesh);
  EXPECT_TRUE(rc.manifold()) << rc.summary();
  EXPECT_EQ(rc.boundary_loops, 0);
  EXPECT_FALSE(coarse.warnings.empty());  // the base is coarser than the patch

  const MorphResult fine = morph(base, t, {.refine_edge = refine_edge_for(t)});
  EXPECT_GT(fine.vertices_added, 0);
  EXPECT_TRUE(points(fine.mesh).allFinite());
  const auto rf = validate(fine.mesh);
  EXPECT_TRUE(rf.ok()) << rf.summary();
  EXPECT_EQ(rf.boundary_loops, 0);
  EXPECT_EQ(rf.euler_characteristic, 2);
  EXPECT_EQ(rf.genus, 0);

  const MorphDeviation dc = morph_deviation(base, t, coarse);
  const MorphDeviation df = morph_deviation(base, t, fine);
  std::printf("cylinder: feature height %.4f; Hausdorff / height: no refinement %.4f, "
              "refine %.4f (%d vertices added)\n",
              df.feature_height, dc.relative(), df.relative(), fine.vertices_added);
  RecordProperty("cylinder_hausdorff_relative_coarse", std::to_string(dc.relative()));
  RecordProperty("cylinder_hausdorff_relative_refined", std::to_string(df.relative()));
  // At most A plus the base's chord sag R(1 − cos(π/64)) = 0.0012; the reconstructed
  // bump keeps most of its height.
  EXPECT_LE(df.feature_height, kA + 0.0013);
  EXPECT_GE(df.feature_height, 0.5 * kA);
  EXPECT_LE(df.hausdorff, 0.1 * df.feature_height);
  EXPECT_GT(dc.hausdorff, 2 * df.hausdorff);
}

TEST(Morph, BadOptionsAreInvalidInput) {
  const Mesh base = plane_base();
  const TransferResult t = plane_transfer(base, kA);
  EXPECT_NE(error_of([&] { morph(base, t, {.refine_edge = -1}); }).find("refine_edge"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              morph(base, t, {.refine_edge = std::numeric_limits<double>::quiet_NaN()});
            }).find("refine_edge"),
            std::string::npos);
  EXPECT_NE(error_of([&] { morph(base, t, {.tolerance = -1}); }).find("tolerance"),
            std::string::npos);
  // Absurdly small refinement: refused before any work, naming the cap and
  // the patch's edge length.
  const std::string tiny = error_of([&] { morph(base, t, {.refine_edge = 1e-5}); });
  EXPECT_NE(tiny.find("max_added_vertices"), std::string::npos) << tiny;
  EXPECT_NE(tiny.find("mean edge length"), std::string::npos) << tiny;
  // The cap holds while splitting too.
  const std::string capped =
      error_of([&] { morph(base, t, {.refine_edge = 1.0 / 32, .max_added_vertices = 50}); });
  EXPECT_NE(capped.find("max_added_vertices 50"), std::string::npos) << capped;
  EXPECT_THROW(refine_edge_for(t, 0.0), InvalidInput);
}

TEST(Morph, MismatchedTransfersAreInvalidInput) {
  const Mesh base = plane_base();
  const TransferResult t = plane_transfer(base, kA);
  EXPECT_NE(error_of([&] { morph(base, TransferResult{}); }).find("no blended patch"),
            std::string::npos);
  // Same vertex count, moved: another base.
  Mesh other = base;
  points(other).col(2).array() += 0.5;
  EXPECT_NE(error_of([&] { morph(other, t); }).find("another base"), std::string::npos);
  const Mesh smaller = synth::plane({.size_x = 3, .size_y = 3, .nx = 11, .ny = 11});
  EXPECT_NE(error_of([&] { morph(smaller, t); }).find("another base"), std::string::npos);
  TransferResult bad = t;
  bad.fit.aligned_uv.conservativeResize(10, 2);
  EXPECT_NE(error_of([&] { morph(base, bad); }).find("aligned patch UV"), std::string::npos);
  bad = t;
  bad.fit.region_uv.uv(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_NE(error_of([&] { morph(base, bad); }).find("not finite"), std::string::npos);
}

// A region that does not surround the footprint: either patch vertices fall
// outside it, or its boundary lies on the footprint's.
TEST(Morph, FootprintReachingTheRegionBoundaryIsInvalidInput) {
  const Mesh base = plane_base();
  const TransferResult small = plane_transfer(base, kA, -0.25, 1.0, -0.3, 0.5);
  const std::string out = error_of([&] { morph(base, small); });
  EXPECT_NE(out.find("outside the base region"), std::string::npos) << out;
  // Patch [−0.3, 0.7]² on the region [−0.3, 0.7]²: the region's boundary
  // vertices lie on the footprint's boundary.
  const TransferResult flush = plane_transfer(base, kA, -0.3, 1.0, -0.3, 0.7);
  const std::string touch = error_of([&] { morph(base, flush, {.refine_edge = 0.05}); });
  EXPECT_NE(touch.find("reaches the boundary of the base region"), std::string::npos) << touch;
}
