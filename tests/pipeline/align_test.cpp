// 2-D alignment (libblend/pipeline/align.h): Procrustes recovers rigid motions, the
// Ceres models reduce to it in the rigid limit, recover scale, interpolate
// with a free warp, resist outliers with a robust loss, and refuse
// undetermined input.
#include "libblend/pipeline/align.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <random>

namespace {

using blend::solvers::align_2d;
using blend::solvers::AlignLoss;
using blend::solvers::AlignModel;
using blend::solvers::AlignOptions;
using blend::solvers::MatX2;
using blend::solvers::procrustes_2d;
using blend::solvers::SolverError;

Eigen::Matrix2d rot(double a) {
  Eigen::Matrix2d R;
  R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return R;
}

/// k points in [−1, 1]² from a fixed seed (uniform from raw 64-bit draws).
MatX2 points(int k, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  MatX2 P(k, 2);
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < 2; ++j) P(i, j) = 2.0 * (static_cast<double>(rng() >> 11) * 0x1p-53) - 1.0;
  return P;
}

MatX2 transform(const MatX2& P, const Eigen::Matrix2d& A, const Eigen::Vector2d& t) {
  MatX2 Q(P.rows(), 2);
  for (Eigen::Index i = 0; i < P.rows(); ++i) Q.row(i) = (A * P.row(i).transpose() + t).transpose();
  return Q;
}

const double kAngle = 0.7;
const Eigen::Vector2d kShift(3.0, -1.5);

TEST(Procrustes, RecoversARigidMotionExactly) {
  const MatX2 A = points(12, 1);
  const MatX2 C = transform(A, rot(kAngle), kShift);
  const auto r = procrustes_2d(A, C);
  EXPECT_NEAR(r.angle, kAngle, 1e-14);
  EXPECT_LE((r.transform.translation - kShift).norm(), 1e-13);
  EXPECT_NEAR(r.transform.linear.determinant(), 1.0, 1e-14);
  EXPECT_LE(r.max_residual, 1e-13);
}

TEST(Procrustes, RecoversARigidMotionOfNoisyPoints) {
  const int k = 400;
  const MatX2 A = points(k, 2);
  MatX2 C = transform(A, rot(-2.5), kShift);
  const double sigma = 1e-3;
  C += sigma * points(k, 3);  // uniform noise of std σ/√3 per coordinate
  const auto r = procrustes_2d(A, C);
  // Rotation error ~ noise / (spread · √k): ≈ 1e-3/(0.8·20) ≈ 5e-5.
  EXPECT_NEAR(r.angle, -2.5, 3e-4);
  EXPECT_LE((r.transform.translation - kShift).norm(), 3e-4);
  EXPECT_GT(r.rms, 0.2 * sigma);
  EXPECT_LT(r.rms, sigma);
}

TEST(Procrustes, NeverReturnsAMirror) {
  const MatX2 A = points(10, 4);
  MatX2 C = A;
  C.col(0) *= -1.0;  // a reflection: best proper rotation, det +1
  const auto r = procrustes_2d(A, C);
  EXPECT_NEAR(r.transform.linear.determinant(), 1.0, 1e-14);
  EXPECT_GT(r.rms, 0.1);
}

TEST(Procrustes, WeightsSelectTheReferencesThatCount) {
  MatX2 A = points(8, 5);
  MatX2 C = transform(A, rot(kAngle), kShift);
  C.row(7) += Eigen::RowVector2d(5.0, 5.0);  // an outlier ...
  Eigen::VectorXd w = Eigen::VectorXd::Ones(8);
  w[7] = 0.0;  // ... with weight zero
  const auto r = procrustes_2d(A, C, w);
  EXPECT_NEAR(r.angle, kAngle, 1e-13);
  EXPECT_LE((r.transform.translation - kShift).norm(), 1e-12);
}

TEST(Procrustes, TwoPointsAndCollinearPointsDetermineARotation) {
  MatX2 A(3, 2);
  A << 0, 0, 1, 0, 2.5, 0;
  const MatX2 C = transform(A, rot(kAngle), kShift);
  const auto r = procrustes_2d(A, C);
  EXPECT_NEAR(r.angle, kAngle, 1e-14);
  const auto r2 = procrustes_2d(A.topRows(2), C.topRows(2));
  EXPECT_NEAR(r2.angle, kAngle, 1e-14);
}

TEST(AlignCeres, RigidModelMatchesProcrustes) {
  const int k = 30;
  const MatX2 A = points(k, 6);
  MatX2 C = transform(A, rot(1.1), kShift) + 0.01 * points(k, 7);
  const auto p = procrustes_2d(A, C);
  for (bool from_procrustes : {true, false}) {
    const auto r = align_2d(A, C, {}, {.model = AlignModel::rigid,
                                       .init_from_procrustes = from_procrustes});
    EXPECT_TRUE(r.converged) << r.message;
    EXPECT_NEAR(r.angle, p.angle, 1e-9);
    EXPECT_LE((r.transform.translation - p.transform.translation).norm(), 1e-9);
    EXPECT_NEAR(r.rms, p.rms, 1e-12);
  }
}

TEST(AlignCeres, LargeStretchWeightIsTheRigidLimit) {
  const int k = 30;
  const MatX2 A = points(k, 8);
  // Data that wants to stretch: anisotropic scale + noise.
  Eigen::Matrix2d S;
  S << 1.2, 0.1, 0.1, 0.9;
  const MatX2 C = transform(A, rot(0.4) * S, kShift) + 0.01 * points(k, 9);
  const auto p = procrustes_2d(A, C);
  for (AlignModel m : {AlignModel::scale, AlignModel::stretch, AlignModel::warp}) {
    const auto r = align_2d(A, C, {}, {.model = m, .stretch_weight = 1e12});
    EXPECT_NEAR(r.angle, p.angle, 1e-9) << to_string(m);
    EXPECT_LE((r.transform.translation - p.transform.translation).norm(), 1e-9) << to_string(m);
    const MatX2 fr = r.transform.apply_rows(A), fp = p.transform.apply_rows(A);
    EXPECT_LE((fr - fp).cwiseAbs().maxCoeff(), 1e-9) << to_string(m);
  }
  // And a small weight really does stretch.
  const auto free_fit = align_2d(A, C, {}, {.model = AlignModel::stretch, .stretch_weight = 0.0});
  EXPECT_LT(free_fit.rms, 0.5 * p.rms);
  EXPECT_LE((free_fit.stretch - S).cwiseAbs().maxCoeff(), 0.02);
}

TEST(AlignCeres, RecoversAUniformScale) {
  const MatX2 A = points(20, 10);
  const double s = 1.37;
  const MatX2 C = transform(A, s * rot(-0.3), kShift);
  const auto r = align_2d(A, C, {}, {.model = AlignModel::scale, .stretch_weight = 0.0});
  EXPECT_TRUE(r.converged) << r.message;
  EXPECT_NEAR(r.scale, s, 1e-10);
  EXPECT_NEAR(r.angle, -0.3, 1e-10);
  EXPECT_LE(r.max_residual, 1e-9);
  // The rigid fit cannot do that.
  EXPECT_GT(procrustes_2d(A, C).rms, 0.1);
  // With a penalty the scale is pulled towards 1 but stays above it.
  const auto pen = align_2d(A, C, {}, {.model = AlignModel::scale, .stretch_weight = 1.0});
  EXPECT_GT(pen.scale, 1.0);
  EXPECT_LT(pen.scale, s);
}

TEST(AlignCeres, FreeWarpMatchesEveryReference) {
  // 9 references on a 3×3 layout inside a 4×4-cell grid, each displaced
  // differently: no rigid or affine map fits, the free warp does.
  MatX2 A(9, 2);
  int q = 0;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) A.row(q++) << -0.8 + 0.8 * i + 0.05 * j, -0.8 + 0.8 * j;
  MatX2 C = transform(A, rot(0.2), kShift) + 0.05 * points(9, 11);
  Eigen::AlignedBox2d box(Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, 1));
  const auto r = align_2d(A, C, {}, {.model = AlignModel::warp, .stretch_weight = 0.0,
                                     .warp_cells = 4, .warp_box = box});
  EXPECT_LE(r.max_residual, 1e-9) << r.message;
  EXPECT_TRUE(r.transform.has_warp());
  // The same references with a positive weight are only approximated.
  const auto smooth = align_2d(A, C, {}, {.model = AlignModel::warp, .stretch_weight = 1.0,
                                          .warp_cells = 4, .warp_box = box});
  EXPECT_GT(smooth.max_residual, 1e-4);
  EXPECT_LT(smooth.rms, procrustes_2d(A, C).rms);
}

TEST(AlignCeres, RobustLossDownWeightsAnOutlier) {
  const int k = 15;
  const MatX2 A = points(k, 12);
  MatX2 C = transform(A, rot(kAngle), kShift);
  C.row(3) += Eigen::RowVector2d(0.8, -0.6);  // one gross outlier
  const auto plain = align_2d(A, C, {}, {.model = AlignModel::rigid});
  const double plain_err = std::abs(plain.angle - kAngle) +
                           (plain.transform.translation - kShift).norm();
  for (AlignLoss loss : {AlignLoss::huber, AlignLoss::cauchy}) {
    const auto robust = align_2d(A, C, {}, {.model = AlignModel::rigid, .loss = loss,
                                            .loss_scale = 0.01});
    const double err = std::abs(robust.angle - kAngle) +
                       (robust.transform.translation - kShift).norm();
    EXPECT_LT(err, 0.1 * plain_err) << to_string(loss) << ": " << err << " vs " << plain_err;
    EXPECT_GT(robust.residuals[3], 0.9);  // the outlier keeps its residual
  }
  EXPECT_GT(plain_err, 1e-2);
}

TEST(AlignErrors, FewerThanTwoReferences) {
  MatX2 A(1, 2), C(1, 2);
  A << 0, 0;
  C << 1, 1;
  EXPECT_THROW(procrustes_2d(A, C), SolverError);
  EXPECT_THROW(align_2d(A, C), SolverError);
  try {
    procrustes_2d(A, C);
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("fewer than 2 references"), std::string::npos);
  }
}

TEST(AlignErrors, CoincidentReferencesLeaveTheRotationUndetermined) {
  MatX2 A(4, 2), C(4, 2);
  A.rowwise() = Eigen::RowVector2d(0.3, 0.3);
  C = points(4, 13);
  try {
    procrustes_2d(A, C);
    FAIL();
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("rotation undetermined"), std::string::npos) << e.what();
  }
  EXPECT_THROW(procrustes_2d(C, A), SolverError);  // coincident targets
  MatX2 B = points(4, 14);
  B.row(1) = B.row(0) + Eigen::RowVector2d(1e-14, 0);  // nearly coincident pair
  B.row(2) = B.row(0);
  B.row(3) = B.row(0);
  EXPECT_THROW(procrustes_2d(B, C), SolverError);
}

TEST(AlignErrors, CollinearReferencesLeaveTheStretchUndetermined) {
  MatX2 A(5, 2);
  for (int i = 0; i < 5; ++i) A.row(i) << 0.3 * i, 0.6 * i + 1e-6 * (i % 2);  // nearly a line
  const MatX2 C = transform(A, rot(kAngle), kShift);
  for (AlignModel m : {AlignModel::stretch, AlignModel::warp}) {
    try {
      align_2d(A, C, {}, {.model = m});
      FAIL() << to_string(m);
    } catch (const SolverError& e) {
      EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
    }
  }
  // Rigid / scale: a rotation is determined by points on a line.
  EXPECT_NEAR(align_2d(A, C, {}, {.model = AlignModel::rigid}).angle, kAngle, 1e-9);
  EXPECT_LT(blend::solvers::reference_spread(A).aspect, 1e-3);
}

TEST(AlignErrors, InvalidSizesWeightsAndOptions) {
  const MatX2 A = points(5, 15), C = points(5, 16);
  EXPECT_THROW(procrustes_2d(A, C.topRows(4)), SolverError);
  EXPECT_THROW(procrustes_2d(A, C, Eigen::VectorXd::Ones(4)), SolverError);
  EXPECT_THROW(procrustes_2d(A, C, -Eigen::VectorXd::Ones(5)), SolverError);
  EXPECT_THROW(procrustes_2d(A, C, Eigen::VectorXd::Zero(5)), SolverError);
  MatX2 N = A;
  N(2, 1) = std::nan("");
  EXPECT_THROW(procrustes_2d(N, C), SolverError);
  EXPECT_THROW(align_2d(A, C, {}, {.stretch_weight = -1.0}), SolverError);
  EXPECT_THROW(align_2d(A, C, {}, {.loss = AlignLoss::huber, .loss_scale = 0.0}), SolverError);
  EXPECT_THROW(align_2d(A, C, {}, {.model = AlignModel::warp, .warp_cells = 0}), SolverError);
  Eigen::AlignedBox2d small(Eigen::Vector2d(0, 0), Eigen::Vector2d(0.1, 0.1));
  EXPECT_THROW(align_2d(A, C, {}, {.model = AlignModel::warp, .warp_box = small}), SolverError);
}

}  // namespace
