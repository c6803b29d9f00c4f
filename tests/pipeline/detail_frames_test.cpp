// The detail carried in the thin-plate's local frames, and the feature tails
// ARAP holds there (libblend/pipeline/detail_frames.h).
#include "libblend/pipeline/detail_frames.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "libblend/core/errors.h"
#include "libblend/synth/synth.h"

namespace blend {
namespace {

// One Gaussian bump on the flat unit square; its exact support is z = 0.
struct FlatBump {
  synth::Patch p;
  Mesh support;
};

FlatBump flat_bump(int resolution) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.count = 1;
  o.amplitude = 0.05;
  o.sigma = 0.08;
  FlatBump b{synth::bump_patch(o), Mesh()};
  b.support = make_mesh(b.p.support, faces(b.p.mesh));
  return b;
}

std::vector<int> smooth_of(const synth::Patch& p) {
  std::vector<int> smooth;
  for (size_t i = 0; i < p.feature_mask.size(); ++i)
    if (!p.feature_mask[i]) smooth.push_back(static_cast<int>(i));
  return smooth;
}

std::vector<int> all_vertices(const Mesh& m) {
  std::vector<int> v(m.n_vertices());
  for (size_t i = 0; i < v.size(); ++i) v[i] = static_cast<int>(i);
  return v;
}

}  // namespace

TEST(DetailFrames, RigidMotionOfTheThinPlateMovesTheDetailRigidly) {
  const FlatBump b = flat_bump(33);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::RowVector3d t(0.4, 1.0, -2.0);
  const MatX3 moved = (MatX3(points(b.support)) * R.transpose()).rowwise() + t;
  const MatX3 Q = transported_detail(b.p.mesh, b.support, moved, all_vertices(b.p.mesh));
  const MatX3 expect = (MatX3(points(b.p.mesh)) * R.transpose()).rowwise() + t;
  EXPECT_LT((Q - expect).cwiseAbs().maxCoeff(), 1e-12);
}

// 𝒫′ = the support wrapped onto a cylinder of radius R (arc length kept):
// the detail, along z at rest, comes out along the cylinder's normal, with
// its length, up to the one-ring's discretisation.
TEST(DetailFrames, WrappedThinPlateCarriesTheHeightAlongTheNewNormal) {
  const FlatBump b = flat_bump(65);
  const double R = 1.0;
  const MatX3 S = points(b.support), P = points(b.p.mesh);
  MatX3 wrapped(S.rows(), 3);
  for (Eigen::Index i = 0; i < S.rows(); ++i) {
    const double a = S(i, 0) / R;
    wrapped.row(i) << R * std::sin(a), S(i, 1), R * std::cos(a);
  }
  const MatX3 Q = transported_detail(b.p.mesh, b.support, wrapped, all_vertices(b.p.mesh));
  double worst = 0.0;
  for (Eigen::Index i = 0; i < S.rows(); ++i) {
    const double a = S(i, 0) / R;
    const Eigen::RowVector3d expect =
        wrapped.row(i) + P(i, 2) * Eigen::RowVector3d(std::sin(a), 0.0, std::cos(a));
    worst = std::max(worst, (Q.row(i) - expect).norm());
  }
  EXPECT_LT(worst, 1e-3 * 0.05);
}

TEST(DetailFrames, TailAnchorsAreTheFeatureVerticesBelowTheFractionOfThePeak) {
  const FlatBump b = flat_bump(33);
  const std::vector<int> smooth = smooth_of(b.p);
  const double peak = *std::max_element(b.p.height.begin(), b.p.height.end());
  for (double f : {0.2, 0.8}) {
    const std::vector<int> anchors = tail_anchors(b.p.mesh, b.support, smooth, f);
    std::vector<int> expect;
    for (size_t i = 0; i < b.p.height.size(); ++i)
      if (b.p.feature_mask[i] && std::abs(b.p.height[i]) <= f * peak) expect.push_back(static_cast<int>(i));
    EXPECT_EQ(anchors, expect) << f;
    EXPECT_FALSE(anchors.empty());
  }
  EXPECT_TRUE(tail_anchors(b.p.mesh, b.support, smooth, 0.0).empty());
  // Every feature vertex below the peak, but never the peak itself.
  const std::vector<int> most = tail_anchors(b.p.mesh, b.support, smooth, 0.999999);
  const auto top = std::max_element(b.p.height.begin(), b.p.height.end()) - b.p.height.begin();
  EXPECT_FALSE(std::binary_search(most.begin(), most.end(), static_cast<int>(top)));
  EXPECT_THROW(tail_anchors(b.p.mesh, b.support, smooth, std::nan("")), InvalidInput);
  EXPECT_THROW(tail_anchors(b.p.mesh, Mesh(), smooth, 0.5), InvalidInput);
}

// Two bumps joined down their tails into one feature component, one 0.6 of
// the other's height: each is measured against its own top, so the small
// one keeps its top fifth free as the tall one does.
TEST(DetailFrames, AJoinedSmallerBumpKeepsItsOwnTopFree) {
  Mesh plate = make_mesh(MatX3(points(flat_bump(41).support)), faces(flat_bump(41).p.mesh));
  Mesh patch = plate;
  auto X = points(patch);
  std::vector<int> smooth;
  int tall = -1, small = -1;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const Eigen::Vector2d q(X(i, 0), X(i, 1));
    const double a = 0.05 * std::exp(-(q - Eigen::Vector2d(-0.12, 0)).squaredNorm() / (2 * 0.06 * 0.06));
    const double b = 0.03 * std::exp(-(q - Eigen::Vector2d(0.12, 0)).squaredNorm() / (2 * 0.06 * 0.06));
    X(i, 2) = a + b;
    if (a + b < 1e-4) smooth.push_back(static_cast<int>(i));
    if (tall < 0 || X(i, 2) > X(tall, 2)) tall = static_cast<int>(i);
    if (q.x() > 0 && (small < 0 || X(i, 2) > X(small, 2))) small = static_cast<int>(i);
  }
  const std::vector<int> anchors = tail_anchors(patch, plate, smooth, 0.8);
  auto anchored = [&](int v) { return std::binary_search(anchors.begin(), anchors.end(), v); };
  EXPECT_FALSE(anchored(tall));
  EXPECT_FALSE(anchored(small));
  // The small bump's top: free where it stands above 0.8 of the small peak,
  // held below it (a single global peak would hold all of it).
  int free_small = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    if (X(i, 0) > 0.06 && X(i, 2) > 0.8 * X(small, 2)) free_small += !anchored(static_cast<int>(i));
  EXPECT_GT(free_small, 1);
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    if (X(i, 0) > 0.06 && X(i, 2) < 0.7 * X(small, 2) && X(i, 2) >= 1e-4)
      EXPECT_TRUE(anchored(static_cast<int>(i))) << i;
}

}  // namespace blend
