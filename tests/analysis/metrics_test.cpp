// libblend/analysis/metrics.h: distortion metrics on synthetic transfers whose answer
// is known (rigid motion, scaled heights, a leaned feature, stretch, flips,
// distance to a base).
#include "libblend/analysis/metrics.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <numbers>

#include "libblend/core/errors.h"
#include "libblend/synth/synth.h"
#include "libblend/pipeline/transfer.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

constexpr double kPi = std::numbers::pi;

// A flat 20×20 grid (the thin-plate) and the same grid with a Gaussian bump
// centred on the vertex (0.5, 0.5) (the patch); the feature is r < 0.2.
struct Case {
  Mesh patch, plate;
  SegmentResult seg;
  int centre = -1;
};

Case bump_case() {
  Case c;
  c.plate = test::grid(20, 20);
  c.patch = c.plate;
  auto X = points(c.patch);
  c.seg.is_feature.assign(static_cast<size_t>(X.rows()), 0);
  FeatureComponent comp;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double r = std::hypot(X(i, 0) - 0.5, X(i, 1) - 0.5);
    if (r < 1e-9) c.centre = static_cast<int>(i);
    if (r < 0.2) {
      X(i, 2) = 0.1 * std::exp(-r * r / (2 * 0.06 * 0.06));
      comp.vertices.push_back(static_cast<int>(i));
      c.seg.feature.push_back(static_cast<int>(i));
      c.seg.is_feature[static_cast<size_t>(i)] = 1;
    } else {
      c.seg.smooth.push_back(static_cast<int>(i));
    }
  }
  c.seg.components.push_back(comp);
  return c;
}

Eigen::Matrix3d rotation(double degrees, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(degrees * kPi / 180.0, axis.normalized()).toRotationMatrix();
}

Mesh moved(const Mesh& m, const Eigen::Matrix3d& R, const Eigen::RowVector3d& t) {
  MatX3 V = points(m) * R.transpose();
  V.rowwise() += t;
  return with_points(m, V);
}

// Bumps well inside a flat patch (≥ 6σ from the boundary), heights below
// the mask exactly 0 so that the support is exactly flat.
Mesh flat_bump_patch(int resolution) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.count = 2;
  o.amplitude = 0.06;
  o.sigma = 0.04;
  synth::Patch p = test::interior_bump_patch(o, 6.0);
  auto X = points(p.mesh);
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    if (!p.feature_mask[static_cast<size_t>(i)]) X(i, 2) = 0.0;
  return p.mesh;
}

}  // namespace

TEST(Metrics, RigidMotionOfPatchAndPlateIsUndistorted) {
  const Case c = bump_case();
  const Eigen::Matrix3d R = rotation(37, {1, 2, -0.5});
  const Eigen::RowVector3d t(0.3, -2, 5);
  const Mesh blended = moved(c.patch, R, t), fitted = moved(c.plate, R, t);
  const auto m = measure_distortion(c.patch, c.plate, blended, fitted, c.seg, &fitted);
  ASSERT_EQ(m.components.size(), 1u);
  const auto& k = m.components[0];
  EXPECT_NEAR(k.height, 0.1, 1e-12);
  EXPECT_EQ(k.apex, c.centre);
  EXPECT_EQ(k.foot, c.centre);
  EXPECT_LT(m.shape_rms, 1e-9);
  EXPECT_LT(m.shape_max, 1e-9);
  EXPECT_LT(k.tilt_before, 1e-6);
  EXPECT_LT(m.tilt_change_max, 1e-6);
  EXPECT_LT(m.rigid_residual_max, 1e-9);
  for (double q : m.stretch.edge_ratio) EXPECT_NEAR(q, 1.0, 1e-12);
  for (double q : m.stretch.area_ratio) EXPECT_NEAR(q, 1.0, 1e-12);
  EXPECT_EQ(m.stretch.flipped_faces, 0);
  ASSERT_TRUE(m.base.measured);
  EXPECT_LT(m.base.max, 1e-9);
}

TEST(Metrics, HeightsScaledByTenPercentGiveTenPercentShapeError) {
  const Case c = bump_case();
  MatX3 Y = points(c.plate) + 1.1 * (points(c.patch) - points(c.plate));
  const Mesh blended = with_points(c.patch, Y);
  const auto m = measure_distortion(c.patch, c.plate, blended, c.plate, c.seg);
  EXPECT_NEAR(m.shape_max, 0.1, 1e-9);
  EXPECT_GT(m.shape_rms, 0.0);
  EXPECT_LT(m.shape_rms, 0.1);
  EXPECT_LT(m.tilt_change_max, 1e-6);
  // Scaling is not rigid: the residual is positive (and below 10% of the
  // height over the diameter).
  EXPECT_GT(m.rigid_residual_max, 1e-4);
  EXPECT_LT(m.rigid_residual_max, 0.1 * 0.1 / m.components[0].diameter);
  EXPECT_FALSE(m.base.measured);
  // Per vertex: 10% of each vertex's own height over the component's, 0 on
  // the smooth part, and its RMS over the features is shape_rms.
  ASSERT_EQ(m.vertex_shape_error.size(), c.patch.n_vertices());
  double sum_sq = 0.0, max = 0.0;
  for (std::size_t i = 0; i < m.vertex_shape_error.size(); ++i) {
    if (!c.seg.is_feature[i]) EXPECT_EQ(m.vertex_shape_error[i], 0.0);
    sum_sq += m.vertex_shape_error[i] * m.vertex_shape_error[i];
    max = std::max(max, m.vertex_shape_error[i]);
  }
  EXPECT_NEAR(std::sqrt(sum_sq / double(c.seg.feature.size())), m.shape_rms, 1e-12);
  EXPECT_NEAR(max, 0.1, 1e-9);
}

TEST(Metrics, FeatureLeanedByTenDegreesGivesTenDegreesTilt) {
  const Case c = bump_case();
  const auto T = points(c.plate);
  const Eigen::RowVector3d foot = T.row(c.centre);
  const Eigen::Matrix3d R = rotation(10, {1, 1, 0});
  MatX3 Y = points(c.patch);
  for (int i : c.seg.components[0].vertices) Y.row(i) = (Y.row(i) - foot) * R.transpose() + foot;
  const Mesh blended = with_points(c.patch, Y);
  const auto m = measure_distortion(c.patch, c.plate, blended, c.plate, c.seg);
  const auto& k = m.components[0];
  EXPECT_NEAR(k.tilt_before, 0.0, 1e-6);
  EXPECT_NEAR(k.tilt_after, 10.0, 1e-6);
  EXPECT_NEAR(k.tilt_change, 10.0, 1e-6);
  EXPECT_LT(k.rigid_residual, 1e-9);  // a rotation is rigid
  EXPECT_GT(k.shape_max, 0.05);       // but the local shape changed
}

TEST(Metrics, TiltIsMeasuredInTheFittedPlatesFrame) {
  // Lean the support and the feature together by 25°: no tilt change, but
  // leaning only the feature's support (not the feature) shows 25°.
  const Case c = bump_case();
  const Eigen::Matrix3d R = rotation(25, {0, 1, 0});
  // Rotations about the feature's foot (0.5, 0.5, 0).
  const Eigen::RowVector3d foot = points(c.plate).row(c.centre);
  const Eigen::RowVector3d t = foot - foot * R.transpose();
  const Mesh fitted = moved(c.plate, R, t);
  const Mesh together = moved(c.patch, R, t);
  EXPECT_LT(measure_distortion(c.patch, c.plate, together, fitted, c.seg).tilt_change_max, 1e-6);
  MatX3 Y = points(fitted);
  for (int i : c.seg.components[0].vertices) Y.row(i) = points(c.patch).row(i);
  const auto m = measure_distortion(c.patch, c.plate, with_points(c.patch, Y), fitted, c.seg);
  EXPECT_NEAR(m.tilt_change_max, 25.0, 1e-6);
}

TEST(Metrics, StretchAndFlips) {
  const Case c = bump_case();
  const Mesh doubled = moved(c.plate, 2 * Eigen::Matrix3d::Identity(), Eigen::RowVector3d::Zero());
  auto m = measure_distortion(c.patch, c.plate, doubled, doubled, c.seg);
  for (double q : m.stretch.edge_ratio) EXPECT_NEAR(q, 2.0, 1e-12);
  for (double q : m.stretch.area_ratio) EXPECT_NEAR(q, 4.0, 1e-12);
  EXPECT_EQ(m.stretch.flipped_faces, 0);
  // Push one interior vertex far across its neighbours: its faces fold over.
  MatX3 U = points(c.plate);
  const int v = 1 + 21;  // (1, 1)
  U.row(v) += Eigen::RowVector3d(0.12, 0.12, 0);
  m = measure_distortion(c.patch, c.plate, c.patch, with_points(c.plate, U), c.seg);
  EXPECT_GE(m.stretch.flipped_faces, 1);
  EXPECT_NEAR(m.stretch.edge_ratio[2], 1.0, 1e-12);  // most edges untouched
  EXPECT_GT(m.stretch.edge_ratio[4], 2.0);
}

TEST(Metrics, DistanceToBaseIsPointToTriangle) {
  // A coarse base plane 0.1 below: every fitted vertex is 0.1 from it,
  // though most are much farther from any base vertex.
  const Case c = bump_case();
  MatX3 B = points(test::grid(2, 2, 4.0, 4.0));
  B.col(0).array() -= 1.5;
  B.col(1).array() -= 1.5;
  B.col(2).array() = -0.1;
  const Mesh base = with_points(test::grid(2, 2, 4.0, 4.0), B);
  const auto m = measure_distortion(c.patch, c.plate, c.patch, c.plate, c.seg, &base);
  ASSERT_TRUE(m.base.measured);
  EXPECT_NEAR(m.base.rms, 0.1, 1e-12);
  EXPECT_NEAR(m.base.max, 0.1, 1e-12);
  EXPECT_NEAR(m.base.max_relative, 0.1 / std::sqrt(2.0), 1e-12);
}

TEST(Metrics, RejectsMismatchedMeshes) {
  const Case c = bump_case();
  const Mesh other = test::grid(3, 3);
  EXPECT_THROW(measure_distortion(c.patch, c.plate, other, c.plate, c.seg), InvalidInput);
  SegmentResult bad = c.seg;
  bad.components[0].vertices.push_back(100000);
  EXPECT_THROW(measure_distortion(c.patch, c.plate, c.patch, c.plate, bad), InvalidInput);
}

// End to end: a flat patch onto a plane is a rigid motion for the
// rigid-invariant methods, and the metrics say so.
TEST(Metrics, TransferOntoAPlaneMeasuresNoDistortion) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 61, .ny = 61});
  Mesh patch = flat_bump_patch(33);
  auto X = points(patch);
  X.col(0).array() += 0.1;
  X.col(2).array() += 0.02;
  for (const std::string method : {"arap", "biharmonic", "lattice"}) {
    TransferOptions o;
    o.reconstruct.method = method;
    o.segment.dilate = 2;
    const TransferResult r = transfer(patch, base, {}, o);
    const auto m = measure_distortion(patch, r.thin_plate.mesh, r.blended, r.fit.fitted,
                                      r.segmentation, &base);
    ASSERT_EQ(m.components.size(), r.segmentation.components.size()) << method;
    ASSERT_FALSE(m.components.empty()) << method;
    EXPECT_LT(m.shape_max, 1e-4) << method;
    // The two bumps form one component, its apex on one bump and its foot
    // between them: no upright axis, but its axis still turns rigidly.
    for (const auto& k : m.components) EXPECT_LT(k.tilt_change, 0.01) << method;
    EXPECT_LT(m.rigid_residual_max, 1e-5) << method;
    EXPECT_NEAR(m.stretch.edge_ratio[0], 1.0, 1e-5) << method;
    EXPECT_NEAR(m.stretch.edge_ratio[4], 1.0, 1e-5) << method;
    EXPECT_EQ(m.stretch.flipped_faces, 0) << method;
    EXPECT_LT(m.base.max_relative, 1e-6) << method;
  }
}

// Figure 14: on a cylinder ARAP keeps the bumps' axes along the normal
// better than biharmonic, and its shape error is smaller.
TEST(Metrics, ArapTiltsLessThanBiharmonicOnACylinder) {
  const double R = 0.75;
  const Mesh base = synth::cylinder({.radius = R, .height = 3.0, .n_around = 192, .n_along = 96});
  Mesh patch = flat_bump_patch(41);
  // Tangent to the cylinder at (R, 0, 1.5), normal +x, patch x along +y.
  Eigen::Matrix3d F;
  F.col(0) = Eigen::Vector3d::UnitY();
  F.col(1) = Eigen::Vector3d::UnitZ();
  F.col(2) = Eigen::Vector3d::UnitX();
  MatX3 V = points(patch) * F.transpose();
  V.rowwise() += Eigen::RowVector3d(R + 0.01, 0, 1.5);
  patch = with_points(patch, V);
  std::map<std::string, DistortionMetrics> m;
  for (const std::string method : {"arap", "biharmonic"}) {
    TransferOptions o;
    o.reconstruct.method = method;
    const TransferResult r = transfer(patch, base, {}, o);
    m[method] = measure_distortion(patch, r.thin_plate.mesh, r.blended, r.fit.fitted,
                                   r.segmentation, &base);
    std::printf("cylinder %-10s shape rms %.4f max %.4f tilt %.3f deg rigid %.5f\n",
                method.c_str(), m[method].shape_rms, m[method].shape_max,
                m[method].tilt_change_max, m[method].rigid_residual_max);
  }
  EXPECT_LT(m["arap"].tilt_change_max, m["biharmonic"].tilt_change_max);
  EXPECT_LT(m["arap"].shape_rms, m["biharmonic"].shape_rms);
  EXPECT_LT(m["arap"].base.max_relative, 0.01);
}

// A wedge ridge: a straight ridge whose height rises along its length, so
// its apex is at the high end, a third of the patch from the foot (nearest
// the centroid) while only 0.02 high: the axis is within 4° of the tangent.
// Known answer: no axis, and no tilt aggregate, while a bump has one. Bending
// the ridge with the plate (a transfer that follows the support) would
// otherwise read as a large tilt.
TEST(Metrics, ComponentsWithoutAnUprightAxisAreLeftOutOfTheTilt) {
  Case ring;
  ring.plate = test::grid(40, 40);
  ring.patch = ring.plate;
  auto X = points(ring.patch);
  ring.seg.is_feature.assign(static_cast<size_t>(X.rows()), 0);
  FeatureComponent comp;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double along = X(i, 0), across = X(i, 1) - 0.5;
    const double z = along >= 0.2 && along <= 0.8
                         ? 0.02 * (along - 0.1) / 0.7 * std::exp(-across * across / (2 * 0.03 * 0.03))
                         : 0.0;
    if (z > 0.02 * 0.02) {
      X(i, 2) = z;
      comp.vertices.push_back(static_cast<int>(i));
      ring.seg.feature.push_back(static_cast<int>(i));
      ring.seg.is_feature[static_cast<size_t>(i)] = 1;
    } else {
      ring.seg.smooth.push_back(static_cast<int>(i));
    }
  }
  ring.seg.components.push_back(comp);
  const auto m = measure_distortion(ring.patch, ring.plate, ring.patch, ring.plate, ring.seg);
  ASSERT_EQ(m.components.size(), 1u);
  EXPECT_FALSE(m.components[0].has_axis);
  EXPECT_EQ(m.tilt_components, 0);
  EXPECT_TRUE(std::isnan(m.tilt_change_max));
  EXPECT_LT(m.shape_rms, 1e-12);  // the shape error still applies
  const Case c = bump_case();
  const auto b = measure_distortion(c.patch, c.plate, c.patch, c.plate, c.seg);
  EXPECT_TRUE(b.components[0].has_axis);
  EXPECT_EQ(b.tilt_components, 1);
  EXPECT_LT(b.tilt_change_max, 1e-9);
}
