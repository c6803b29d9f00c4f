// Tests of solvers/deform/arap.h: rigid motions are reproduced (both energies),
// untouched constraints leave the mesh unchanged, the energy never
// increases, 1 and 2 threads give bit-identical results, the factorization
// is reused for new targets and redone for a new constrained set, the
// energy with few free vertices among many counts every cell, the
// rotation fit handles reflections and flat cells, and bad input throws.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "io/mesh_io.h"
#include "libblend/core/mesh.h"
#include "libblend/synth/synth.h"
#include "solvers/deform/arap.h"
#include "tests/test_support.h"

namespace blend::solvers {
// Named, not anonymous: the unity build puts this file next to others with
// helpers of the same names.
namespace arap_tests {

struct Arrays {
  RowMatX3 V;
  RowMatX3i F;
};

Arrays arrays(const Mesh& mesh) { return {RowMatX3(points(mesh)), RowMatX3i(faces(mesh))}; }

std::vector<int> every_kth(Eigen::Index n, int k, int offset = 0) {
  std::vector<int> c;
  for (Eigen::Index i = offset; i < n; i += k) c.push_back(static_cast<int>(i));
  return c;
}

RowMatX3 gather(const RowMatX3& X, const std::vector<int>& idx) {
  RowMatX3 Y(static_cast<Eigen::Index>(idx.size()), 3);
  for (std::size_t k = 0; k < idx.size(); ++k) Y.row(static_cast<Eigen::Index>(k)) = X.row(idx[k]);
  return Y;
}

double diagonal(const RowMatX3& V) { return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm(); }

/// Deterministic pseudo-random perturbation in [−a, a].
RowMatX3 jitter(const RowMatX3& V, double a, unsigned seed) {
  std::mt19937_64 rng(seed);
  RowMatX3 W = V;
  for (Eigen::Index i = 0; i < W.size(); ++i)
    W.data()[i] += a * (2.0 * static_cast<double>(rng() >> 11) / 9007199254740992.0 - 1.0);
  return W;
}

Eigen::Matrix3d some_rotation() {
  return Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
}

RowMatX3 rigid(const RowMatX3& V, const Eigen::Matrix3d& R, const Eigen::RowVector3d& t) {
  return (V * R.transpose()).rowwise() + t;
}

/// The bump-on-cylinder problem: a flat bump patch whose smooth vertices are
/// sent to their ground-truth place on a cylinder of radius `radius`.
struct BentPatch {
  Arrays mesh;
  std::vector<int> constrained;
  RowMatX3 targets;
  RowMatX3 truth;  ///< the patch wrapped isometrically (features along the normal)
};

BentPatch bent_bump_patch(int resolution, double radius) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.count = 3;
  o.amplitude = 0.06;
  o.sigma = 0.05;
  o.patch.seed = 7;
  const synth::Patch p = synth::bump_patch(o);
  BentPatch b;
  b.mesh = arrays(p.mesh);
  synth::PatchOptions cyl = o.patch;
  cyl.support = synth::SupportKind::cylinder;
  cyl.support_radius = radius;
  const auto n = b.mesh.V.rows();
  b.truth.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector2d uv = p.uv.row(i).transpose();
    b.truth.row(i) = (synth::support_point(cyl, uv) +
                      p.height[static_cast<std::size_t>(i)] * synth::support_normal(cyl, uv))
                         .transpose();
    if (!p.feature_mask[static_cast<std::size_t>(i)]) b.constrained.push_back(static_cast<int>(i));
  }
  b.targets = gather(b.truth, b.constrained);
  return b;
}

/// One solve per thread count, otherwise with options `o`.
std::vector<ArapResult> solve_with_threads(const BentPatch& b, ArapOptions o,
                                           std::initializer_list<int> threads) {
  std::vector<ArapResult> results;
  for (int t : threads) {
    o.num_threads = t;
    results.push_back(arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o));
  }
  return results;
}

// ---------------------------------------------------------------------------
// Rotation fit
// ---------------------------------------------------------------------------

Eigen::Matrix3d reference_rotation(const Eigen::Matrix3d& C) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

TEST(ClosestRotation, MatchesSvdWithReflectionFix) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int reflected = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Eigen::Matrix3d C;
    for (int k = 0; k < 9; ++k) C.data()[k] = u(rng);
    if (trial % 3 == 1) C.col(2) = 0.3 * C.col(0) - 0.7 * C.col(1);  // rank 2
    if (C.determinant() < 0) ++reflected;
    const Eigen::Matrix3d R = closest_rotation(C);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    const Eigen::Matrix3d Rref = reference_rotation(C);
    // Same maximiser of tr(RᵀC) (unique for rank >= 2 and distinct σ2, σ3).
    EXPECT_NEAR((R.transpose() * C).trace(), (Rref.transpose() * C).trace(), 1e-10);
    EXPECT_LE((R - Rref).norm(), 1e-7) << "trial " << trial << "\n" << C;
  }
  EXPECT_GT(reflected, 500);  // the reflection branch was exercised
}

TEST(ClosestRotation, RecoversRotationOfFlatAndIsotropicCells) {
  const Eigen::Matrix3d Rt = some_rotation();
  // Isotropic flat cell (repeated singular values, rank 2) and a full one.
  const Eigen::Matrix3d flat = Eigen::Vector3d(2.0, 2.0, 0.0).asDiagonal();
  const Eigen::Matrix3d full = Eigen::Vector3d(1.0, 1.0, 1.0).asDiagonal();
  EXPECT_LE((closest_rotation(Rt * flat) - Rt).norm(), 1e-14);
  EXPECT_LE((closest_rotation(Rt * full) - Rt).norm(), 1e-14);
  // A reflection: the closest rotation flips the smallest direction.
  const Eigen::Matrix3d mirror = Eigen::Vector3d(3.0, 2.0, -0.5).asDiagonal();
  EXPECT_LE((closest_rotation(mirror) - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  EXPECT_TRUE(closest_rotation(Eigen::Matrix3d::Zero()).allFinite());
}

// ---------------------------------------------------------------------------
// Accuracy
// ---------------------------------------------------------------------------

class ArapEnergies : public ::testing::TestWithParam<ArapEnergy> {};

TEST_P(ArapEnergies, RigidMotionOfConstraintsIsReproduced) {
  for (const bool closed : {true, false}) {
    const Arrays m = closed ? arrays(test::icosphere(3)) : arrays(test::grid(16, 12, 1.0, 0.8));
    const auto constrained = every_kth(m.V.rows(), 9);
    const Eigen::Matrix3d R = some_rotation();
    const Eigen::RowVector3d t(0.3, -1.2, 2.0);
    const RowMatX3 moved = rigid(m.V, R, t);
    ArapOptions o;
    o.energy = GetParam();
    o.tolerance = 0.0;  // iterate to the rounding floor
    o.max_iterations = 5000;
    ArapDeformer arap;
    arap.precompute(m.V, m.F, constrained, o);
    // From the rest pose (non-rigid once the constraints are applied) and
    // from a jittered guess.
    for (const RowMatX3& guess : {m.V, jitter(m.V, 0.05, 11)}) {
      const ArapResult r = arap.solve(gather(moved, constrained), guess);
      const double err = (r.positions - moved).cwiseAbs().maxCoeff();
      EXPECT_LE(err, 1e-8 * diagonal(m.V)) << (closed ? "sphere" : "grid");
      // Local-global converges linearly; spokes needs ~3000 iterations here
      // to reach the rounding floor of the energy.
      EXPECT_TRUE(r.converged) << r.iterations << " iterations, last E " << r.energy.back();
      EXPECT_LT(r.energy.back(), 1e-20 * r.energy.front());
    }
  }
}

TEST_P(ArapEnergies, UndisplacedConstraintsLeaveTheMeshUnchanged) {
  const Arrays m = arrays(test::icosphere(2));
  const auto constrained = every_kth(m.V.rows(), 5, 2);
  ArapOptions o;
  o.energy = GetParam();
  const ArapResult r = arap_deform(m.V, m.F, constrained, gather(m.V, constrained), RowMatX3(), o);
  EXPECT_LE((r.positions - m.V).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);  // the rest pose is at the energy's rounding floor
  EXPECT_LE(r.energy.front(), 1e-24);
  // From a perturbed start it returns to the rest pose.
  ArapOptions o2 = o;
  o2.tolerance = 0.0;
  o2.max_iterations = 3000;
  const ArapResult r2 =
      arap_deform(m.V, m.F, constrained, gather(m.V, constrained), jitter(m.V, 0.02, 5), o2);
  EXPECT_LE((r2.positions - m.V).cwiseAbs().maxCoeff(), 1e-8 * diagonal(m.V));
}

TEST_P(ArapEnergies, EnergyNeverIncreases) {
  const BentPatch b = bent_bump_patch(33, 0.5);
  ArapOptions o;
  o.energy = GetParam();
  o.tolerance = 0.0;
  o.max_iterations = 60;
  const ArapResult r = arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o);
  ASSERT_EQ(r.energy.size(), static_cast<std::size_t>(r.iterations) + 1);
  ASSERT_GE(r.iterations, 10);
  for (std::size_t k = 1; k < r.energy.size(); ++k) {
    EXPECT_LE(r.energy[k], r.energy[k - 1] * (1.0 + 1e-12) + 1e-30) << "iteration " << k;
  }
  EXPECT_LT(r.energy.back(), 0.5 * r.energy.front());  // it did real work
  EXPECT_EQ(r.iteration_seconds.size(), static_cast<std::size_t>(r.iterations));
  EXPECT_LE(r.max_relative_residual, 1e-8);
  // Constrained rows are exactly the targets.
  for (std::size_t k = 0; k < b.constrained.size(); ++k)
    EXPECT_EQ(r.positions.row(b.constrained[k]), b.targets.row(static_cast<Eigen::Index>(k)));
}

/// The ARAP energy of positions P over every cell of (V, F), evaluated
/// here from the definition: per vertex i, the terms of the faces around i
/// (all three edges: spokes and rims; the two edges at i: spokes), each with
/// half the cotangent of the face's angle opposite the edge, and the best
/// rotation of the cell from an SVD.
double reference_energy(const RowMatX3& V, const RowMatX3i& F, const RowMatX3& P, ArapEnergy kind) {
  double total = 0.0;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    std::vector<std::tuple<double, Eigen::Vector3d, Eigen::Vector3d>> terms;  // w, e, e'
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      if (F(f, 0) != i && F(f, 1) != i && F(f, 2) != i) continue;
      for (int q = 0; q < 3; ++q) {
        const int o = F(f, q), a = F(f, (q + 1) % 3), c = F(f, (q + 2) % 3);
        if (kind == ArapEnergy::Spokes && a != i && c != i) continue;
        const Eigen::Vector3d u = (V.row(a) - V.row(o)).transpose(), v = (V.row(c) - V.row(o)).transpose();
        const double w = 0.5 * u.dot(v) / u.cross(v).norm();
        terms.emplace_back(w, (V.row(a) - V.row(c)).transpose(), (P.row(a) - P.row(c)).transpose());
      }
    }
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& [w, e, d] : terms) C += w * d * e.transpose();
    const Eigen::Matrix3d R = reference_rotation(C);
    for (const auto& [w, e, d] : terms) total += w * (d - R * e).squaredNorm();
  }
  return total;
}

// With few free vertices among many, most cells are constant during the
// solve and are evaluated apart from those the iterations update; the
// energies reported are still those of every cell.
TEST_P(ArapEnergies, FewFreeVerticesReportTheWholeMeshsEnergy) {
  const BentPatch b = bent_bump_patch(33, 0.5);
  // Hold the smooth vertices and 3 of 4 feature vertices at the truth.
  std::vector<char> held(static_cast<std::size_t>(b.mesh.V.rows()), 0);
  for (int i : b.constrained) held[static_cast<std::size_t>(i)] = 1;
  std::vector<int> constrained = b.constrained;
  int feature = 0, free = 0;
  for (Eigen::Index i = 0; i < b.mesh.V.rows(); ++i) {
    if (held[static_cast<std::size_t>(i)]) continue;
    if (feature++ % 4 != 0) {
      constrained.push_back(static_cast<int>(i));
    } else {
      ++free;
    }
  }
  ASSERT_GE(free, 20);
  ASSERT_LE(20 * free, static_cast<int>(b.mesh.V.rows()));  // at most 5 %
  ArapOptions o;
  o.energy = GetParam();
  o.tolerance = 0.0;
  o.max_iterations = 15;
  const RowMatX3 targets = gather(b.truth, constrained);
  const ArapResult r = arap_deform(b.mesh.V, b.mesh.F, constrained, targets, RowMatX3(), o);
  RowMatX3 start = b.mesh.V;
  for (std::size_t k = 0; k < constrained.size(); ++k)
    start.row(constrained[k]) = targets.row(static_cast<Eigen::Index>(k));
  const double e0 = reference_energy(b.mesh.V, b.mesh.F, start, o.energy);
  const double e1 = reference_energy(b.mesh.V, b.mesh.F, r.positions, o.energy);
  EXPECT_NEAR(r.energy.front(), e0, 1e-10 * e0);
  EXPECT_NEAR(r.energy.back(), e1, 1e-10 * e0);
  EXPECT_LT(e1, 0.5 * e0);  // the free vertices did move
}

INSTANTIATE_TEST_SUITE_P(Energies, ArapEnergies,
                         ::testing::Values(ArapEnergy::SpokesAndRims, ArapEnergy::Spokes),
                         [](const auto& info) {
                           return info.param == ArapEnergy::Spokes ? std::string("Spokes")
                                                                   : std::string("SpokesAndRims");
                         });

TEST(Arap, BumpHeightIsKeptWhenBentOntoACylinder) {
  const BentPatch b = bent_bump_patch(49, 0.5);
  ArapOptions o;
  o.tolerance = 1e-8;
  const ArapResult r = arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o);
  EXPECT_TRUE(r.converged);
  // Relative to the bump amplitude: the detail follows the curvature.
  const double err = (r.positions - b.truth).rowwise().norm().maxCoeff();
  EXPECT_LT(err, 0.15 * 0.06);
}

// The deformer renumbers the vertices internally for locality; any input
// numbering must give the same answer. camelhead.off (a real scan) with its
// vertices shuffled, every 10th of the original numbering twisted.
TEST(Arap, TheInputsNumberingDoesNotChangeTheAnswer) {
  const auto path = test::data_file("camelhead.off");
  if (!path) GTEST_SKIP() << "camelhead.off not found (set BLEND_DATA)";
  const Arrays a = arrays(io::read_mesh(*path));
  const Eigen::Index n = a.V.rows();
  std::vector<int> c = every_kth(n, 10);
  RowMatX3 targets(static_cast<Eigen::Index>(c.size()), 3);
  const Eigen::Matrix3d twist = Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Eigen::Vector3d x = a.V.row(c[k]).transpose();
    targets.row(static_cast<Eigen::Index>(k)) = (x[1] > 0 ? twist * x : x).transpose();
  }
  std::vector<int> perm(static_cast<std::size_t>(n));  // perm[old] = new
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(5));
  RowMatX3 Vp(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) Vp.row(perm[i]) = a.V.row(i);
  RowMatX3i Fp = a.F;
  for (Eigen::Index f = 0; f < Fp.rows(); ++f)
    for (int q = 0; q < 3; ++q) Fp(f, q) = perm[a.F(f, q)];
  std::vector<int> cp;
  for (int i : c) cp.push_back(perm[i]);
  ArapOptions o;
  o.max_iterations = 30;
  o.tolerance = 0.0;
  const ArapResult r = arap_deform(a.V, a.F, c, targets, RowMatX3(), o);
  const ArapResult rp = arap_deform(Vp, Fp, cp, targets, RowMatX3(), o);
  double diff = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) diff = std::max(diff, (r.positions.row(i) - rp.positions.row(perm[i])).norm());
  const double diag = (a.V.colwise().maxCoeff() - a.V.colwise().minCoeff()).norm();
  EXPECT_LT(diff, 1e-9 * diag);
  ASSERT_EQ(r.energy.size(), rp.energy.size());
  for (std::size_t k = 0; k < r.energy.size(); ++k) EXPECT_NEAR(r.energy[k], rp.energy[k], 1e-10 * r.energy[0]);
  // The constrained rows are the targets, in the caller's numbering.
  for (std::size_t k = 0; k < c.size(); ++k)
    EXPECT_EQ(r.positions.row(c[k]), targets.row(static_cast<Eigen::Index>(k)));
}

// After the first local step the rotations come from Newton's method started
// at the previous ones; they must be the best rotations: the energy a solve
// reports equals the energy of its positions with rotations fitted from
// scratch (a solve of 0 iterations from those positions).
TEST(Arap, WarmStartedRotationsAreTheBestRotations) {
  const BentPatch b = bent_bump_patch(49, 0.5);
  ArapOptions o;
  o.max_iterations = 25;
  o.tolerance = 0.0;
  ArapDeformer arap;
  arap.precompute(b.mesh.V, b.mesh.F, b.constrained, o);
  const ArapResult r = arap.solve(b.targets);
  ASSERT_EQ(r.iterations, 25);
  o.max_iterations = 0;
  arap.set_options(o);
  const ArapResult cold = arap.solve(b.targets, r.positions);
  EXPECT_NEAR(r.energy.back(), cold.energy.front(), 1e-12 * r.energy.front());
  EXPECT_GT(r.energy.front(), 10.0 * r.energy.back());  // the iterations did move
}

/// A fan of k triangles around vertex 0 (raised by 0.1) with its rim on the
/// unit circle, and `extra` more rows of V and F left for the caller.
Arrays fan(int k, int extra = 0) {
  Arrays a{RowMatX3(k + 1 + extra, 3), RowMatX3i(k + extra, 3)};
  a.V.row(0) << 0.0, 0.0, 0.1;
  for (int q = 0; q < k; ++q) {
    const double t = 2.0 * M_PI * q / k;
    a.V.row(q + 1) << std::cos(t), std::sin(t), 0.0;
  }
  for (int q = 0; q < k; ++q) a.F.row(q) << 0, q + 1, (q + 1) % k + 1;
  return a;
}

// A vertex with more neighbours than a cell gathers on the stack (a fan of
// 100 triangles): its cell takes the heap path and must give the same
// answer. The rim moved rigidly gives the rigid motion of the whole fan.
TEST(Arap, AHighValenceVertexIsHandledLikeAnyOther) {
  const int k = 100;
  const auto [V, F] = fan(k);
  std::vector<int> rim(k);
  std::iota(rim.begin(), rim.end(), 1);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::RowVector3d shift(0.3, -0.2, 0.5);
  const RowMatX3 moved = (V * R.transpose()).rowwise() + shift;
  RowMatX3 targets(k, 3);
  for (int q = 0; q < k; ++q) targets.row(q) = moved.row(q + 1);
  ArapOptions o;
  o.tolerance = 0.0;
  o.max_iterations = 200;
  const ArapResult r = arap_deform(V, F, rim, targets, RowMatX3(), o);
  EXPECT_LT((r.positions.row(0) - moved.row(0)).norm(), 1e-8);
  EXPECT_LT(r.energy.back(), 1e-12 * r.energy.front());
}

// The same fan with one more triangle on its rim, whose outer vertex is the
// only free one: the centre's cell (100 faces) is then constant and is
// evaluated from its faces, on the heap path too.
TEST(Arap, AHighValenceConstantCellCountsInTheEnergy) {
  const int k = 100;
  auto [V, F] = fan(k, 1);
  V.row(k + 1) << 1.1, 0.03, 0.02;
  F.row(k) << 1, k + 1, 2;
  std::vector<int> held(k + 1);
  std::iota(held.begin(), held.end(), 0);
  // A twisted target: the centre and the rim are not a rigid image of the rest.
  RowMatX3 targets(k + 1, 3);
  for (int q = 0; q <= k; ++q) {
    const Eigen::Vector3d x = V.row(q).transpose();
    targets.row(q) = (Eigen::AngleAxisd(0.4 * x[0], Eigen::Vector3d::UnitX()) * x).transpose();
  }
  ArapOptions o;
  o.tolerance = 0.0;
  o.max_iterations = 10;
  const ArapResult r = arap_deform(V, F, held, targets, RowMatX3(), o);
  const double e = reference_energy(V, F, r.positions, o.energy);
  EXPECT_GT(e, 1e-6);
  EXPECT_NEAR(r.energy.back(), e, 1e-10 * e);
}

TEST(Arap, OneAndTwoThreadsAreBitIdentical) {
  const BentPatch b = bent_bump_patch(65, 0.5);  // 4225 vertices: several blocks
  ArapOptions o;
  o.max_iterations = 15;
  o.tolerance = 0.0;
  const std::vector<ArapResult> results = solve_with_threads(b, o, {1, 2, 3});
  for (std::size_t k = 1; k < results.size(); ++k) {
    ASSERT_EQ(results[k].positions.size(), results[0].positions.size());
    EXPECT_EQ(0, std::memcmp(results[k].positions.data(), results[0].positions.data(),
                             sizeof(double) * static_cast<std::size_t>(results[0].positions.size())));
    EXPECT_EQ(results[k].energy, results[0].energy);
  }
}

TEST(Arap, AndersonKeepsTheEnergyMonotoneAndGetsCloserToTheMinimum) {
  const BentPatch b = bent_bump_patch(33, 0.5);
  ArapDeformer arap;
  ArapOptions o;
  o.tolerance = 0.0;
  o.max_iterations = 2000;
  arap.precompute(b.mesh.V, b.mesh.F, b.constrained, o);
  const ArapResult reference = arap.solve(b.targets);  // plain, 2000 iterations
  const double e_min = reference.energy.back();
  o.max_iterations = 25;
  arap.set_options(o);
  const ArapResult plain = arap.solve(b.targets);
  o.anderson = 5;
  arap.set_options(o);
  const ArapResult accelerated = arap.solve(b.targets);
  ASSERT_EQ(accelerated.iterations, 25);
  ASSERT_EQ(accelerated.energy.size(), 26u);
  for (std::size_t k = 1; k < accelerated.energy.size(); ++k)
    EXPECT_LE(accelerated.energy[k], accelerated.energy[k - 1]) << "iteration " << k;
  EXPECT_EQ(plain.anderson_rejected, 0);
  EXPECT_LT(accelerated.anderson_rejected, accelerated.iterations);
  // The excess energy over the minimum shrinks much faster.
  const double plain_gap = plain.energy.back() - e_min;
  const double accelerated_gap = accelerated.energy.back() - e_min;
  EXPECT_GT(plain_gap, 0.0);
  EXPECT_LT(accelerated_gap, 0.1 * plain_gap)
      << "plain " << plain.energy.back() << ", Anderson " << accelerated.energy.back()
      << ", minimum " << e_min;
  for (std::size_t k = 0; k < b.constrained.size(); ++k)
    EXPECT_EQ(accelerated.positions.row(b.constrained[k]),
              b.targets.row(static_cast<Eigen::Index>(k)));
}

TEST(Arap, AndersonConvergesToThePlainIterationsMinimizer) {
  const BentPatch b = bent_bump_patch(33, 0.5);
  ArapOptions o;
  o.tolerance = 1e-12;
  o.max_iterations = 3000;
  const ArapResult plain = arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o);
  o.anderson = 5;
  const ArapResult accelerated =
      arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o);
  EXPECT_TRUE(accelerated.converged);
  EXPECT_LT(accelerated.iterations, plain.iterations / 2)
      << "plain " << plain.iterations << ", Anderson " << accelerated.iterations;
  EXPECT_LT((accelerated.positions - plain.positions).cwiseAbs().maxCoeff(),
            1e-4 * diagonal(b.mesh.V));
}

TEST(Arap, AndersonIsBitIdenticalForAnyThreadCount) {
  const BentPatch b = bent_bump_patch(65, 0.5);
  ArapOptions o;
  o.max_iterations = 15;
  o.tolerance = 0.0;
  o.anderson = 4;
  const std::vector<ArapResult> results = solve_with_threads(b, o, {1, 2, 3});
  for (std::size_t k = 1; k < results.size(); ++k) {
    EXPECT_EQ(0, std::memcmp(results[k].positions.data(), results[0].positions.data(),
                             sizeof(double) * static_cast<std::size_t>(results[0].positions.size())));
    EXPECT_EQ(results[k].energy, results[0].energy);
    EXPECT_EQ(results[k].anderson_rejected, results[0].anderson_rejected);
  }
}

TEST(Arap, FactorizationIsReusedForNewTargetsAndRedoneForANewSet) {
  const BentPatch b = bent_bump_patch(33, 0.5);
  ArapDeformer arap;
  EXPECT_FALSE(arap.ready());
  arap.precompute(b.mesh.V, b.mesh.F, b.constrained);
  EXPECT_EQ(arap.factorization_count(), 1);
  const ArapResult r1 = arap.solve(b.targets);
  const ArapResult r2 = arap.solve(b.targets * 1.5, r1.positions);
  EXPECT_EQ(arap.factorization_count(), 1);
  EXPECT_GT((r2.positions - r1.positions).norm(), 0.1);

  // The same set in another order: rows renumbered, no refactorization,
  // same answer.
  std::vector<int> shuffled(b.constrained.rbegin(), b.constrained.rend());
  arap.set_constrained(shuffled);
  EXPECT_EQ(arap.factorization_count(), 1);
  const RowMatX3 reversed = b.targets.colwise().reverse();
  const ArapResult r3 = arap.solve(reversed);
  EXPECT_LE((r3.positions - r1.positions).cwiseAbs().maxCoeff(), 1e-12);

  // A different set refactors, and the result matches a fresh deformer.
  std::vector<int> fewer(b.constrained.begin(), b.constrained.end() - 5);
  arap.set_constrained(fewer);
  EXPECT_EQ(arap.factorization_count(), 2);
  const RowMatX3 t_fewer = b.targets.topRows(static_cast<Eigen::Index>(fewer.size()));
  const ArapResult r4 = arap.solve(t_fewer);
  const ArapResult fresh = arap_deform(b.mesh.V, b.mesh.F, fewer, t_fewer);
  EXPECT_LE((r4.positions - fresh.positions).cwiseAbs().maxCoeff(), 1e-12);

  // Iteration options change without refactoring; structural ones refuse.
  ArapOptions o = arap.options();
  o.max_iterations = 2;
  arap.set_options(o);
  EXPECT_EQ(arap.solve(t_fewer).iterations, 2);
  EXPECT_EQ(arap.factorization_count(), 2);
  o.energy = ArapEnergy::Spokes;
  EXPECT_THROW(arap.set_options(o), SolverError);
  EXPECT_TRUE(arap.ready());
}

TEST(Arap, IterationLimitIsReportedNotThrown) {
  const BentPatch b = bent_bump_patch(33, 0.5);
  ArapOptions o;
  o.tolerance = 0.0;
  o.max_iterations = 3;
  const ArapResult r = arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 3);
  o.max_iterations = 0;
  const ArapResult r0 = arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o);
  EXPECT_EQ(r0.iterations, 0);
  EXPECT_EQ(r0.energy.size(), 1u);
  EXPECT_EQ(r0.positions.row(b.constrained[0]), b.targets.row(0));
  const int free_vertex = [&] {
    for (int i = 0;; ++i)
      if (!std::binary_search(b.constrained.begin(), b.constrained.end(), i)) return i;
  }();
  EXPECT_EQ(r0.positions.row(free_vertex), b.mesh.V.row(free_vertex));  // free rows: the guess
}

TEST(Arap, EveryBackendAgrees) {
  const BentPatch b = bent_bump_patch(17, 0.5);
  ArapOptions o;
  o.max_iterations = 10;
  o.tolerance = 0.0;
  const ArapResult ref = arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o);
  for (const auto& name : linear_solver_names()) {
    o.backend = name;
    o.linear_solver.tolerance = 1e-13;
    const ArapResult r = arap_deform(b.mesh.V, b.mesh.F, b.constrained, b.targets, RowMatX3(), o);
    EXPECT_LE((r.positions - ref.positions).cwiseAbs().maxCoeff(), 1e-9) << name;
  }
}

// ---------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------

void expect_error(const std::function<void()>& fn, const std::string& fragment) {
  try {
    fn();
    ADD_FAILURE() << "no exception, expected one mentioning: " << fragment;
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("ARAP: ", 0), 0u) << e.what();
  }
}

TEST(Arap, InvalidInputThrowsClearErrors) {
  const Arrays m = arrays(test::grid(4, 4));
  const std::vector<int> c = {0, 5, 24};
  const RowMatX3 T = gather(m.V, c);
  ArapDeformer a;
  expect_error([&] { a.solve(T); }, "before a successful precompute");
  expect_error([&] { a.precompute(m.V, m.F, {}); }, "empty");
  expect_error([&] { a.precompute(m.V, m.F, {0, 25}); }, "outside [0, 25)");
  expect_error([&] { a.precompute(m.V, m.F, {3, 3}); }, "listed twice");
  RowMatX3 Vnan = m.V;
  Vnan(7, 1) = std::nan("");
  expect_error([&] { a.precompute(Vnan, m.F, c); }, "vertex 7 has a non-finite");
  RowMatX3i Fbad = m.F;
  Fbad(2, 1) = 99;
  expect_error([&] { a.precompute(m.V, Fbad, c); }, "face 2");
  Fbad = m.F;
  Fbad(3, 2) = Fbad(3, 0);
  expect_error([&] { a.precompute(m.V, Fbad, c); }, "repeats a vertex");
  ArapOptions bad;
  bad.max_iterations = -1;
  expect_error([&] { a.precompute(m.V, m.F, c, bad); }, "max_iterations");
  bad = {};
  bad.anderson = -1;
  expect_error([&] { a.precompute(m.V, m.F, c, bad); }, "anderson must be in [0, 50]");
  bad.anderson = 51;
  expect_error([&] { a.precompute(m.V, m.F, c, bad); }, "anderson must be in [0, 50]");
  bad = {};
  bad.backend = "nonsense";
  expect_error([&] { a.precompute(m.V, m.F, c, bad); }, "nonsense");
  EXPECT_FALSE(a.ready());

  // Two disjoint triangles, only one constrained; an isolated vertex.
  RowMatX3 V2(7, 3);
  V2 << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0, 9, 9, 9;
  RowMatX3i F2(2, 3);
  F2 << 0, 1, 2, 3, 4, 5;
  expect_error([&] { a.precompute(V2, F2, {0, 6}); }, "component containing vertex 3");
  expect_error([&] { a.precompute(V2, F2, {0, 3}); }, "vertex 6 is in no triangle");
  EXPECT_NO_THROW(a.precompute(V2, F2, {0, 4, 6}));

  a.precompute(m.V, m.F, c);
  expect_error([&] { a.solve(T.topRows(2)); }, "expected one per constrained vertex (3)");
  RowMatX3 Tnan = T;
  Tnan(1, 2) = std::numeric_limits<double>::infinity();
  expect_error([&] { a.solve(Tnan); }, "target 1 (vertex 5) is not finite");
  expect_error([&] { a.solve(T, m.V.topRows(3)); }, "initial_guess has 3 rows");
  RowMatX3 Gnan = m.V;
  Gnan(0, 0) = std::nan("");
  expect_error([&] { a.solve(T, Gnan); }, "initial_guess has non-finite");
  EXPECT_TRUE(a.ready());  // solve errors leave the factorization usable
  expect_error([&] { a.set_constrained({-1}); }, "outside");
  EXPECT_FALSE(a.ready());
}

}  // namespace arap_tests
}  // namespace blend::solvers
