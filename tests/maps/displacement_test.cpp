// Displacement maps (libblend/maps/displacement.h): sampling and frames on
// analytic cases, and the export → apply round trip of a Gaussian bump
// against the generator's ground truth, with an error bound derived from
// the resolutions.
//
// Error bound of the round trip at a base vertex q (flat patch, flat or
// developable base). With M = max ‖∇²h‖ (h the bump height, M = |A|/σ² for
// a Gaussian of amplitude A, attained at its centre):
//  * the patch is a P1 interpolant of h: on a triangle of circumradius ρ,
//    |h − I h| ≤ ½ M ρ² (Taylor at q with Σλ_i(x_i − q) = 0 and
//    Σλ_i|x_i − q|² ≤ ρ²); the patch grid's right triangles of leg h_p
//    have ρ² = h_p²/2, so the texel values are within ¼ M h_p² of h;
//  * bilinear interpolation between texel centres τ apart reproduces
//    linear functions and has Σ w_k |c_k − q|² ≤ τ²/2, so it adds at most
//    ¼ M τ² (and averages the texel errors with positive weights).
// Hence |z'(q) − h(q)| ≤ ¼ M (h_p² + τ²) + ε (ε: float32 storage and the
// parameterization's rounding). It shrinks with τ² until the patch's own
// resolution h_p dominates.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "libblend/maps/displacement.h"
#include "io/mesh_io.h"
#include "libblend/analysis/sweep.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/segment.h"
#include "libblend/pipeline/thinplate.h"
#include "libblend/core/errors.h"
#include "libblend/pipeline/parameterize.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

using namespace blend;
using MatX2 = solvers::MatX2;

namespace {

double bump_height(const synth::Patch& p, const Eigen::Vector2d& uv) {
  double h = 0.0;
  for (const auto& f : p.features) h += synth::feature_height(f, uv);
  return h;
}

/// One Gaussian bump of amplitude A, σ on the flat unit square, resolution r.
synth::Patch one_bump(int resolution, double A = 0.05, double sigma = 0.1,
                      std::uint64_t seed = 7) {
  synth::BumpOptions o;
  o.patch.size = 1.0;
  o.patch.resolution = resolution;
  o.patch.seed = seed;
  o.count = 1;
  o.amplitude = A;
  o.sigma = sigma;
  return synth::bump_patch(o);
}

Mesh support_mesh(const synth::Patch& p) { return make_mesh(p.support, faces(p.mesh)); }

int centre_vertex(int resolution) { return (resolution / 2) * resolution + resolution / 2; }

struct RoundTrip {
  double max_error = 0.0;  // max |z' − h| inside the footprint
  double bound = 0.0;
  int compared = 0;
  int moved_outside = 0;  // vertices outside the footprint that moved
  double max_tangential = 0.0;
};

/// Exports a one-bump patch at `map_res`, applies it at the plane's centre,
/// compares with h at every base vertex whose bilinear stencil lies inside
/// the footprint.
RoundTrip plane_round_trip(int patch_res, int map_res, double rotate_deg = 0.0) {
  const synth::Patch p = one_bump(patch_res);
  const Mesh tp = support_mesh(p);
  MakeMapOptions mo;
  mo.resolution = map_res;
  mo.anchor = centre_vertex(patch_res);  // at (0, 0)
  const MakeMapResult m = make_displacement_map(p.mesh, tp, {}, mo);
  EXPECT_EQ(m.anchor, mo.anchor);
  const double tau = m.map.texel_size();
  EXPECT_NEAR(tau, 1.0 / map_res, 1e-12);

  synth::PlaneOptions po;
  po.size_x = po.size_y = 2.0;
  po.nx = po.ny = 161;  // spacing 1/80, centre vertex at (0, 0)
  const Mesh base = synth::plane(po);
  ApplyMapOptions ao;
  ao.at_vertex = centre_vertex(161);
  ao.rotate_deg = rotate_deg;
  const ApplyMapResult r = apply_displacement_map(base, m.map, ao);
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_EQ(r.diagnostics.uncovered_texels, 0);

  const double M = 0.05 / (0.1 * 0.1);
  const double hp = 1.0 / (patch_res - 1);
  RoundTrip rt;
  rt.bound = 0.25 * M * (hp * hp + tau * tau) + 1e-7;
  const ConstPointsMap B = points(base), D = points(r.mesh);
  const double th = rotate_deg * M_PI / 180.0;
  for (Eigen::Index i = 0; i < B.rows(); ++i) {
    const Eigen::Vector2d q = B.row(i).head<2>().transpose();
    // Map coordinates: the map turned CCW by th.
    const Eigen::Vector2d u(std::cos(th) * q.x() + std::sin(th) * q.y(),
                            -std::sin(th) * q.x() + std::cos(th) * q.y());
    const double inner = 0.5 - 0.5 * tau - 1e-9, outer = 0.5 + 0.5 * tau + 1e-9;
    if (u.cwiseAbs().maxCoeff() <= inner) {
      rt.max_error = std::max(rt.max_error, std::abs(D(i, 2) - bump_height(p, u)));
      rt.max_tangential = std::max(rt.max_tangential, (D.row(i) - B.row(i)).head<2>().norm());
      ++rt.compared;
    } else if (u.cwiseAbs().maxCoeff() > outer) {
      if (D.row(i) != B.row(i)) ++rt.moved_outside;
    }
  }
  return rt;
}

}  // namespace

TEST(DisplacementMap, BilinearSamplingReproducesLinearFunctionsAndRowZeroIsTheTop) {
  DisplacementMap m;
  m.width = 6;
  m.height = 4;
  m.uv_min = {-1.0, 2.0};
  m.uv_max = {-1.0 + 6 * 0.25, 2.0 + 4 * 0.25};
  const auto f = [](const Eigen::Vector2d& q) { return 0.3 - 2.0 * q.x() + 0.5 * q.y(); };
  for (int row = 0; row < m.height; ++row)
    for (int col = 0; col < m.width; ++col) {
      const Eigen::Vector2d c(m.uv_min.x() + (col + 0.5) * 0.25, m.uv_max.y() - (row + 0.5) * 0.25);
      m.dx.push_back(float(f(c)));
      m.dy.push_back(float(row));
      m.dz.push_back(float(col));
      m.height_channel.push_back(0.0f);
      m.mask.push_back(1.0f);
    }
  ASSERT_NO_THROW(m.check());
  EXPECT_DOUBLE_EQ(m.texel_size(), 0.25);
  // Texel (0, 0) is at the top-left corner: u min, v max.
  const auto s00 = sample_displacement_map(m, {m.uv_min.x() + 0.125, m.uv_max.y() - 0.125});
  EXPECT_TRUE(s00.inside);
  EXPECT_DOUBLE_EQ(s00.d.y(), 0.0);
  EXPECT_DOUBLE_EQ(s00.d.z(), 0.0);
  const auto s_bottom = sample_displacement_map(m, {m.uv_min.x() + 0.125, m.uv_min.y() + 0.125});
  EXPECT_DOUBLE_EQ(s_bottom.d.y(), 3.0);
  // Between texel centres the linear function is reproduced (float storage).
  for (const Eigen::Vector2d q : {Eigen::Vector2d(-0.8, 2.2), Eigen::Vector2d(0.3, 2.81),
                                  Eigen::Vector2d(-0.51, 2.5)})
    EXPECT_NEAR(sample_displacement_map(m, q).d.x(), f(q), 1e-6) << q.transpose();
  EXPECT_FALSE(sample_displacement_map(m, {-1.01, 2.5}).inside);
  EXPECT_FALSE(sample_displacement_map(m, {0.0, 3.01}).inside);
}

TEST(DisplacementMap, TangentFramesFollowTheParameterization) {
  const Mesh g = test::grid(4, 3, 2.0, 1.5);
  const ConstPointsMap V = points(g);
  const double a = 0.6;  // UV = rotation by a of (x, y), scaled by 3
  MatX2 uv(V.rows(), 2);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    uv.row(i) << 3 * (std::cos(a) * V(i, 0) - std::sin(a) * V(i, 1)),
        3 * (std::sin(a) * V(i, 0) + std::cos(a) * V(i, 1));
  const TangentFrames fr = tangent_frames(g, uv);
  // ∂x/∂u is the inverse rotation of e_u: (cos a, −sin a, 0).
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    EXPECT_NEAR((fr.tu.row(i) - Eigen::RowVector3d(std::cos(a), -std::sin(a), 0)).norm(), 0, 1e-12);
    EXPECT_NEAR((fr.tv.row(i) - Eigen::RowVector3d(std::sin(a), std::cos(a), 0)).norm(), 0, 1e-12);
    EXPECT_NEAR((fr.n.row(i) - Eigen::RowVector3d(0, 0, 1)).norm(), 0, 1e-12);
  }
}

TEST(DisplacementMap, FrameDisplacementsOfABumpAreItsHeights) {
  const synth::Patch p = one_bump(33);
  const MakeMapResult m = make_displacement_map(p.mesh, support_mesh(p), {}, {});
  for (Eigen::Index i = 0; i < m.frame_displacement.rows(); ++i) {
    EXPECT_NEAR(m.frame_displacement(i, 0), 0.0, 1e-15);
    EXPECT_NEAR(m.frame_displacement(i, 1), 0.0, 1e-15);
    EXPECT_NEAR(m.frame_displacement(i, 2), p.height[i], 1e-15);
  }
  // The image covers the 1 × 1 footprint with 256 texels along a side, plus
  // the padding; every core texel is covered.
  EXPECT_EQ(m.map.width, 256 + 2 * 2);
  EXPECT_EQ(m.map.height, 256 + 2 * 2);
  EXPECT_EQ(m.covered_texels, 256 * 256);
  EXPECT_NEAR(m.map.uv_to_world, 1.0, 1e-12);
  EXPECT_EQ(m.map.frame, kDisplacementFrame);
}

TEST(DisplacementMap, PlaneRoundTripErrorIsWithinTheResolutionBoundAndShrinks) {
  const RoundTrip coarse = plane_round_trip(129, 32);
  const RoundTrip fine = plane_round_trip(129, 128);
  for (const RoundTrip* rt : {&coarse, &fine}) {
    EXPECT_GT(rt->compared, 5000);
    EXPECT_LE(rt->max_error, rt->bound);
    EXPECT_LT(rt->max_tangential, 1e-12);  // a height bump moves vertices along n only
    EXPECT_EQ(rt->moved_outside, 0);
  }
  EXPECT_LT(fine.max_error, 0.5 * coarse.max_error);
  std::printf("plane round trip: res 32 max error %.3e (bound %.3e), res 128 %.3e (bound %.3e)\n",
              coarse.max_error, coarse.bound, fine.max_error, fine.bound);
}

TEST(DisplacementMap, RotationTurnsTheMapAboutTheNormal) {
  // The bump centre is off (0, 0) (seed 7), so a wrong turn direction fails.
  const synth::Patch p = one_bump(65);
  ASSERT_GT(p.features[0].center.norm(), 0.05);
  const RoundTrip rt = plane_round_trip(65, 64, 90.0);
  EXPECT_LE(rt.max_error, rt.bound);
  const RoundTrip rt30 = plane_round_trip(65, 64, 30.0);
  EXPECT_LE(rt30.max_error, rt30.bound);
}

TEST(DisplacementMap, VectorDisplacementTransfersInTheTangentFrame) {
  // P = grid + g(u, v)·a with a tangential + normal direction, 𝒫 = grid.
  const int n = 64;
  const Mesh tp = test::grid(n, n, 1.0, 1.0);
  MatX3 P = points(tp);
  const Eigen::Vector3d a(0.02, -0.01, 0.03);
  const double s = 0.12;
  const auto g = [&](const Eigen::Vector2d& q) {
    return std::exp(-(q - Eigen::Vector2d(0.5, 0.5)).squaredNorm() / (2 * s * s));
  };
  for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) += g(P.row(i).head<2>().transpose()) * a.transpose();
  const Mesh patch = with_points(tp, P);
  MakeMapOptions mo;
  mo.resolution = 128;
  mo.anchor = (n / 2) * (n + 1) + n / 2;  // (0.5, 0.5)
  const MakeMapResult m = make_displacement_map(patch, tp, {}, mo);

  const Mesh base = test::grid(100, 100, 2.0, 2.0);  // centre vertex (1, 1)
  ApplyMapOptions ao;
  ao.at_vertex = 50 * 101 + 50;
  const double M = 1.0 / (s * s);  // max ‖∇²g‖
  const double tau = m.map.texel_size(), hp = 1.0 / n;
  for (const DisplacementMode mode : {DisplacementMode::Vector, DisplacementMode::Height}) {
    ao.mode = mode;
    const ApplyMapResult r = apply_displacement_map(base, m.map, ao);
    const ConstPointsMap B = points(base), D = points(r.mesh);
    const Eigen::Vector3d dir = mode == DisplacementMode::Vector ? a : Eigen::Vector3d(0, 0, a.z());
    int compared = 0;
    for (Eigen::Index i = 0; i < B.rows(); ++i) {
      // Base (1, 1) + q shows the patch point (0.5, 0.5) + q.
      const Eigen::Vector2d q = B.row(i).head<2>().transpose() - Eigen::Vector2d(1.0, 1.0);
      if (q.cwiseAbs().maxCoeff() > 0.5 - 0.5 * tau - 1e-9) continue;
      const Eigen::Vector3d expected = g(q + Eigen::Vector2d(0.5, 0.5)) * dir;
      const Eigen::Vector3d got = (D.row(i) - B.row(i)).transpose();
      for (int k = 0; k < 3; ++k)
        EXPECT_LE(std::abs(got[k] - expected[k]),
                  0.25 * M * std::abs(dir[k]) * (hp * hp + tau * tau) + 1e-7)
            << "vertex " << i << " component " << k;
      ++compared;
    }
    EXPECT_GT(compared, 1000);
  }
}

TEST(DisplacementMap, CylinderRoundTripDisplacesAlongTheRadius) {
  // The open tube's mesh is intrinsically flat (planar quads), so its ARAP
  // map is an isometry up to the iterations' tolerance: the bump's height
  // appears radially, at geodesic coordinates (along the axis = +u, the
  // reference; around = −v, since v = n × u).
  const synth::Patch p = one_bump(65);
  MakeMapOptions mo;
  mo.resolution = 64;
  mo.anchor = centre_vertex(65);
  const MakeMapResult m = make_displacement_map(p.mesh, support_mesh(p), {}, mo);
  synth::CylinderOptions co;
  co.radius = 1.0;
  co.height = 3.0;
  co.n_around = 160;
  co.n_along = 121;  // axial spacing 1/40
  const Mesh base = synth::cylinder(co);
  const int ring = 60, k0 = 40;  // z = 1.5, angle 2π·40/160 = π/2
  ApplyMapOptions ao;
  ao.at_vertex = ring * co.n_around + k0;
  ao.reference = Eigen::Vector3d::UnitZ();
  const ApplyMapResult r = apply_displacement_map(base, m.map, ao);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  const double chord = 2.0 * std::sin(M_PI / co.n_around);  // unrolled vertex spacing
  const double tau = m.map.texel_size(), hp = 1.0 / 64, M = 0.05 / 0.01;
  // UV error of the ARAP map, from its measured edge-length error over the
  // region (lengths up to the region's radius), times max |∇h| = A/σ·e^−½.
  const double uv_error = r.diagnostics.distortion.edge_length_error_max * r.diagnostics.region_radius;
  const double bound = 0.25 * M * (hp * hp + tau * tau) + (0.05 / 0.1) * uv_error + 1e-7;
  const ConstPointsMap B = points(base), D = points(r.mesh);
  double max_err = 0.0;
  int compared = 0;
  for (int j = 0; j < co.n_along; ++j)
    for (int k = 0; k < co.n_around; ++k) {
      const int i = j * co.n_around + k;
      const Eigen::Vector2d q((j - ring) * co.height / (co.n_along - 1), -(k - k0) * chord);
      const double radial = D.row(i).head<2>().norm() - 1.0;
      if (q.cwiseAbs().maxCoeff() <= 0.5 - 0.5 * tau - 1e-3) {
        max_err = std::max(max_err, std::abs(radial - bump_height(p, q)));
        EXPECT_NEAR(D(i, 2), B(i, 2), 1e-9);  // no axial motion
        ++compared;
      } else if (q.cwiseAbs().maxCoeff() > 0.6) {
        EXPECT_EQ(D.row(i), B.row(i)) << "vertex " << i << " outside the map moved";
      }
    }
  EXPECT_GT(compared, 800);
  EXPECT_LE(max_err, bound);
  std::printf("cylinder round trip: max error %.3e (bound %.3e, ARAP edge-length error %.2e)\n",
              max_err, bound, r.diagnostics.distortion.edge_length_error_max);
}

TEST(DisplacementMap, FeatureMaskKeepsTheRestOfTheBaseInPlace) {
  const synth::Patch p = one_bump(33);
  const MakeMapResult m = make_displacement_map(p.mesh, support_mesh(p), p.feature_mask, {});
  EXPECT_GT(m.masked_texels, 0);
  EXPECT_LT(m.masked_texels, m.covered_texels);
  const Mesh base = synth::plane({.size_x = 2, .size_y = 2, .nx = 41, .ny = 41});
  ApplyMapOptions ao;
  ao.at_vertex = centre_vertex(41);
  const ApplyMapResult r = apply_displacement_map(base, m.map, ao);
  // Default anchor: the feature centroid → the bump's centre lands on the vertex.
  const Eigen::Vector2d c = p.features[0].center;
  const ConstPointsMap B = points(base), D = points(r.mesh);
  const double reach = p.features[0].radius + 2.0 / 32 + m.map.texel_size() + 2.0 / 40;
  std::vector<int> moved;
  for (Eigen::Index i = 0; i < B.rows(); ++i) {
    if (D.row(i) == B.row(i)) continue;
    moved.push_back(int(i));
    EXPECT_LE(B.row(i).head<2>().norm(), reach) << "vertex " << i;
  }
  EXPECT_EQ(moved, r.displaced);
  EXPECT_NEAR(D(ao.at_vertex, 2), bump_height(p, c), 0.15 * 0.05);
}

TEST(DisplacementMap, BadInputIsRefusedWithAClearError) {
  const synth::Patch p = one_bump(17);
  const Mesh tp = support_mesh(p);
  const MatX2 uv = p.uv;
  EXPECT_THROW(make_displacement_map(p.mesh, test::grid(3, 3), uv, {}), InvalidInput);
  EXPECT_THROW(make_displacement_map(p.mesh, tp, MatX2(uv.topRows(10)), {}), InvalidInput);
  EXPECT_THROW(make_displacement_map(p.mesh, tp, uv, std::vector<std::uint8_t>(5, 1)), InvalidInput);
  MatX2 mirrored = uv;
  mirrored.col(0) *= -1.0;
  try {
    make_displacement_map(p.mesh, tp, mirrored, {});
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("non-positive signed area"), std::string::npos);
  }
  EXPECT_THROW(make_displacement_map(p.mesh, tp, uv, {}, {.resolution = 1}), InvalidInput);
  EXPECT_THROW(make_displacement_map(p.mesh, tp, uv, {}, {.anchor = 100000}), InvalidInput);

  const MakeMapResult m = make_displacement_map(p.mesh, tp, uv, {}, {.resolution = 16});
  const Mesh base = synth::plane({});
  EXPECT_THROW(apply_displacement_map(base, m.map, {.at_vertex = -1}), InvalidInput);
  EXPECT_THROW(apply_displacement_map(base, m.map, {.at_vertex = 33 * 33}), InvalidInput);
  EXPECT_THROW(apply_displacement_map(base, m.map, {.at_vertex = 0, .scale = 0.0}), InvalidInput);
  DisplacementMap empty = m.map;
  std::fill(empty.mask.begin(), empty.mask.end(), 0.0f);
  EXPECT_THROW(apply_displacement_map(base, empty, {.at_vertex = 500}), InvalidInput);
  DisplacementMap broken = m.map;
  broken.dz[3] = NAN;
  EXPECT_THROW(apply_displacement_map(base, broken, {.at_vertex = 500}), InvalidInput);
}

TEST(DisplacementMap, MapLargerThanAnOpenBaseWarnsAboutUncoveredTexels) {
  const synth::Patch p = one_bump(33);
  const MakeMapResult m = make_displacement_map(p.mesh, support_mesh(p), {}, {.resolution = 32});
  const Mesh base = synth::plane({.size_x = 0.5, .size_y = 0.5, .nx = 21, .ny = 21});
  const ApplyMapResult r = apply_displacement_map(base, m.map, {.at_vertex = centre_vertex(21)});
  EXPECT_GT(r.diagnostics.uncovered_texels, 0);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("masked texels fall outside the base region"), std::string::npos);
  EXPECT_EQ(r.diagnostics.displaced_vertices, 21 * 21);
}

// Automatic resolution: kAutoTexelsPerEdge texels per mean UV edge, clamped.
// A grid patch of side 1 with r vertices along a side has edges 1/(r−1)
// (axis) and √2/(r−1) (diagonals): mean (2 + √2)/(3(r−1)).
TEST(DisplacementMap, AutomaticResolutionGivesTexelsFinerThanThePatchEdges) {
  for (int r : {17, 129, 400}) {
    const synth::Patch p = one_bump(r);
    const MakeMapResult m = make_displacement_map(p.mesh, support_mesh(p), {}, {});
    const double mean_edge = (2.0 + std::sqrt(2.0)) / (3.0 * (r - 1));
    const int wanted = static_cast<int>(std::ceil(kAutoTexelsPerEdge / mean_edge));
    const int expected = std::clamp(wanted, kAutoMinResolution, kAutoMaxResolution);
    EXPECT_NEAR(m.resolution, expected, 1) << r;
    EXPECT_EQ(m.map.width, m.resolution + 2 * MakeMapOptions{}.padding) << r;
  }
  const synth::Patch p = one_bump(33);
  EXPECT_THROW(make_displacement_map(p.mesh, support_mesh(p), {}, {.resolution = -1}), InvalidInput);
}

// Real data: a relief disk cut from beast.obj (its mean edge about 1/30 of
// its diagonal), its map applied onto decimated-knight.off scaled so that
// the disk spans a fifth of the knight, whose edges are then about 6.6 times
// longer than the disk's. Without refinement the knight's few vertices under
// the map cannot carry the relief: the result misses the map's own surface
// by a large part of its height. With refinement (the default tolerance,
// 2-texel edges) it is within 5% of the height everywhere (one-sided
// Hausdorff over the masked texels) and adds vertices only under the map.
TEST(DisplacementMap, RefinementKeepsARealReliefOnACoarserRealBase) {
  const auto beast_file = test::data_file("beast.obj");
  const auto knight_file = test::data_file("decimated-knight.off");
  if (!beast_file || !knight_file) GTEST_SKIP() << "beast.obj / decimated-knight.off not found";
  const Mesh beast = io::read_mesh(*beast_file);
  const double radius = 0.05 * bounding_box_diagonal(beast);
  const Mesh disk = cut_disk(beast, relief_center(beast, radius), radius);
  const SegmentResult seg = segment(disk);
  const ThinPlateResult tp = thin_plate(disk, seg);
  MakeMapOptions mo;
  const MakeMapResult m = make_displacement_map(disk, tp.mesh, seg.is_feature, mo);
  const Mesh knight = io::read_mesh(*knight_file);
  const double scale = 0.2 * bounding_box_diagonal(knight) / bounding_box_diagonal(disk);
  for (int at : {10, 100}) {
    ApplyMapOptions ao;
    ao.at_vertex = at;
    ao.scale = scale;
    const ApplyMapResult coarse = apply_displacement_map(knight, m.map, ao);
    ao.refine_edge = refine_edge_for(m.map, scale);
    const ApplyMapResult fine = apply_displacement_map(knight, m.map, ao);
    const auto& c = coarse.diagnostics;
    const auto& f = fine.diagnostics;
    std::printf("beast relief on the knight at vertex %d: deviation / map height %.3f without "
                "refinement (%d vertices displaced), %.3f with (%d vertices added)\n",
                at, c.deviation_max_relative, c.displaced_vertices, f.deviation_max_relative,
                f.vertices_added);
    EXPECT_GT(c.deviation_max_relative, 0.25) << at;
    EXPECT_LT(f.deviation_max_relative, 0.05) << at;
    EXPECT_EQ(f.map_height, c.map_height);
    EXPECT_EQ(c.vertices_added, 0);
    EXPECT_GT(f.vertices_added, 1000);
    EXPECT_EQ(fine.mesh.n_vertices(), knight.n_vertices() + static_cast<size_t>(f.vertices_added));
    // The knight stays closed and keeps its genus: Euler characteristic 2.
    EXPECT_EQ(static_cast<long>(fine.mesh.n_vertices()) - static_cast<long>(fine.mesh.n_edges()) +
                  static_cast<long>(fine.mesh.n_faces()), 2);
    // Base vertices keep their indices; those away from the map keep their place.
    const ConstPointsMap K = points(knight), R = points(fine.mesh);
    int kept = 0;
    for (Eigen::Index i = 0; i < K.rows(); ++i) kept += K.row(i) == R.row(i);
    EXPECT_GE(kept, static_cast<int>(knight.n_vertices()) - c.region_vertices);
  }
  ApplyMapOptions bad;
  bad.at_vertex = 10;
  bad.scale = scale;
  bad.refine_edge = -1.0;
  EXPECT_THROW(apply_displacement_map(knight, m.map, bad), InvalidInput);
  bad.refine_edge = 1e-9;
  EXPECT_THROW(apply_displacement_map(knight, m.map, bad), InvalidInput);  // too many vertices
  bad.refine_edge = refine_edge_for(m.map, scale);
  bad.refine_tolerance = 1.0;
  EXPECT_THROW(apply_displacement_map(knight, m.map, bad), InvalidInput);
  bad.refine_tolerance = 0.002;
  bad.max_added_vertices = -1;
  EXPECT_THROW(apply_displacement_map(knight, m.map, bad), InvalidInput);
  EXPECT_THROW(refine_edge_for(m.map, 0.0), InvalidInput);
}
