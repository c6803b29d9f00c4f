// ARAP parameterization numerics (solvers/deform/arap_param.h) on meshes built in
// code: isometry of developable patches, injectivity and orientation,
// monotone energy, thread-count independence, error cases.
#include "solvers/common/timer.h"
#include "solvers/deform/arap_param.h"
#include "tests/solvers/param_support.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <chrono>
#include <cmath>

#include "libblend/core/mesh.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

namespace {

using blend::solvers::arap_parameterize;
using blend::solvers::ArapInit;
using blend::solvers::ArapParameterizer;
using blend::solvers::ArapParamOptions;
using blend::solvers::ArapStop;
using blend::solvers::MatX2;
using blend::solvers::MatX3d;
using blend::solvers::MatX3int;
using blend::solvers::SolverError;

using blend::test::bumpy_sphere_patch;
using blend::test::from_mesh;
using blend::test::VF;

/// Smooth support of a synthetic patch (no features): developable for the
/// flat and cylinder supports.
VF support(blend::synth::SupportKind kind, int resolution, double radius = 1.0,
           blend::synth::PatchShape shape = blend::synth::PatchShape::square) {
  blend::synth::BumpOptions o;
  o.patch.shape = shape;
  o.patch.resolution = resolution;
  o.patch.size = 1.0;
  o.patch.support = kind;
  o.patch.support_radius = radius;
  o.count = 0;
  const auto p = blend::synth::bump_patch(o);
  return {p.support, blend::faces(p.mesh)};
}


/// Tall bumps on a coarse grid: the unconstrained global step flips
/// triangles, so the line search must shorten steps (7 of 31 iterations).
VF tall_bumps() {
  blend::synth::BumpOptions o;
  o.patch.resolution = 33;
  o.count = 2;
  o.amplitude = 0.6;
  o.sigma = 0.06;
  return from_mesh(blend::synth::bump_patch(o).mesh);
}

double min_signed_area(const MatX3int& F, const MatX2& uv) {
  return blend::solvers::signed_uv_areas(F, uv).minCoeff();
}

TEST(ArapParam, CylinderPieceIsAnIsometry) {
  const VF m = support(blend::synth::SupportKind::cylinder, 17, 0.8);
  const auto r = arap_parameterize(m.V, m.F,
                                   {.max_iterations = 20000, .relative_tolerance = 0.0,
                                    .energy_tolerance = 1e-20, .threads = 2});
  EXPECT_TRUE(r.report.converged) << to_string(r.report.stop) << " after "
                                  << r.report.iterations << ", E = " << r.report.energy;
  EXPECT_EQ(r.report.flipped, 0);
  const auto d = blend::solvers::uv_distortion(m.V, m.F, r.uv);
  EXPECT_LE(d.edge_length_error_max, 1e-6);
  EXPECT_NEAR(d.area_ratio, 1.0, 1e-6);
  EXPECT_NEAR(d.symmetric_dirichlet, 4.0, 1e-9);
  RecordProperty("edge_length_error_max", std::to_string(d.edge_length_error_max));
  RecordProperty("iterations", r.report.iterations);
  std::printf("cylinder piece: %d iterations, E = %.3g, edge error %.3g\n", r.report.iterations,
              r.report.energy, d.edge_length_error_max);
}

TEST(ArapParam, SymmetricDirichletAlsoFindsTheIsometryMonotonically) {
  const VF m = support(blend::synth::SupportKind::cylinder, 13, 0.8);
  const auto r = arap_parameterize(
      m.V, m.F,
      {.energy = blend::solvers::ParamEnergy::symmetric_dirichlet, .max_iterations = 2000,
       .relative_tolerance = 0.0, .energy_tolerance = 1e-18});
  EXPECT_TRUE(r.report.converged) << to_string(r.report.stop) << " E " << r.report.energy;
  const auto d = blend::solvers::uv_distortion(m.V, m.F, r.uv);
  EXPECT_LE(d.edge_length_error_max, 1e-6);
  EXPECT_EQ(d.flipped, 0);
  const auto& h = r.report.energy_history;
  for (std::size_t k = 1; k < h.size(); ++k) EXPECT_LE(h[k], h[k - 1]) << k;
}

TEST(ArapParam, FlatDiskFromEveryInitIsAnIsometry) {
  const VF m = support(blend::synth::SupportKind::flat, 15, 1.0, blend::synth::PatchShape::disk);
  for (ArapInit init : {ArapInit::tutte, ArapInit::harmonic, ArapInit::lscm, ArapInit::plane}) {
    const auto r = arap_parameterize(m.V, m.F,
                                     {.init = init, .max_iterations = 20000,
                                      .relative_tolerance = 0.0, .energy_tolerance = 1e-20});
    EXPECT_EQ(r.report.init_used, init) << to_string(init);
    EXPECT_EQ(r.report.init_flipped, 0) << to_string(init);
    const auto d = blend::solvers::uv_distortion(m.V, m.F, r.uv);
    EXPECT_LE(d.edge_length_error_max, 1e-6) << to_string(init);
    EXPECT_EQ(d.flipped, 0);
  }
}

TEST(ArapParam, PlaneStartOfATiltedFlatPatchIsAnIsometryThatKeepsOrientation) {
  VF m = support(blend::synth::SupportKind::flat, 21);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, -2.0, 0.5).normalized()).toRotationMatrix();
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    m.V.row(v) = (R * m.V.row(v).transpose() + Eigen::Vector3d(3.0, -1.0, 2.0)).transpose();
  for (bool reversed : {false, true}) {
    MatX3int F = m.F;
    if (reversed) F.col(1).swap(F.col(2));
    const auto r = arap_parameterize(m.V, F, {.init = ArapInit::plane, .max_iterations = 0});
    EXPECT_EQ(r.report.init_used, ArapInit::plane) << reversed;
    EXPECT_EQ(r.report.init_flipped, 0) << reversed;
    EXPECT_GT(min_signed_area(F, r.uv), 0.0) << reversed;  // no mirror image
    const auto d = blend::solvers::uv_distortion(m.V, F, r.uv);
    EXPECT_LE(d.edge_length_error_max, 1e-12) << reversed;  // a plane projects exactly
    EXPECT_NEAR(r.report.initial_energy, 0.0, 1e-20) << reversed;
  }
}

TEST(ArapParam, PlaneStartFallsBackToLscmWhenTheSurfaceFoldsOverItsPlane) {
  // A cylinder piece wrapped over 1/0.22 rad ≈ 260°: its projection onto
  // the least-squares plane folds over, LSCM (exact here) does not.
  const VF m = support(blend::synth::SupportKind::cylinder, 25, 0.22);
  const auto r = arap_parameterize(m.V, m.F, {.init = ArapInit::plane, .max_iterations = 300});
  EXPECT_GT(r.report.init_flipped, 0);
  EXPECT_EQ(r.report.init_requested, ArapInit::plane);
  EXPECT_EQ(r.report.init_used, ArapInit::lscm);
  EXPECT_GT(min_signed_area(m.F, r.uv), 0.0);
  EXPECT_LE(blend::solvers::uv_distortion(m.V, m.F, r.uv).edge_length_error_max, 1e-6);
}

TEST(ArapParam, OrientationFollowsTheNormalsAndMirroredInputStaysPositive) {
  const VF m = bumpy_sphere_patch(25);
  const auto r = arap_parameterize(m.V, m.F, {.max_iterations = 200});
  EXPECT_GT(min_signed_area(m.F, r.uv), 0.0);

  MatX3int Fr = m.F;
  Fr.col(1).swap(Fr.col(2));  // every face reversed: normals flip
  const auto rr = arap_parameterize(m.V, Fr, {.max_iterations = 200});
  EXPECT_GT(min_signed_area(Fr, rr.uv), 0.0);
  // Same intrinsic problem: the two maps are mirror images of each other
  // (same edge lengths), and the reversed one read with the original
  // vertex order is negative everywhere.
  EXPECT_LT(blend::solvers::signed_uv_areas(m.F, rr.uv).maxCoeff(), 0.0);
  const auto d = blend::solvers::uv_distortion(m.V, m.F, r.uv);
  const auto dr = blend::solvers::uv_distortion(m.V, Fr, rr.uv);
  EXPECT_NEAR(d.symmetric_dirichlet, dr.symmetric_dirichlet, 1e-6);
  EXPECT_NEAR(r.report.energy, rr.report.energy, 1e-9);
}

TEST(ArapParam, EnergyNeverIncreasesAndNoTriangleFlips) {
  const VF m = bumpy_sphere_patch(33);
  const auto r = arap_parameterize(m.V, m.F, {.max_iterations = 300, .relative_tolerance = 1e-9});
  const auto& h = r.report.energy_history;
  ASSERT_EQ(static_cast<int>(h.size()), r.report.iterations + 1);
  ASSERT_GE(h.size(), 3u);
  for (std::size_t k = 1; k < h.size(); ++k) {
    EXPECT_LE(h[k], h[k - 1] * (1.0 + 1e-12)) << "iteration " << k;
  }
  EXPECT_LT(h.back(), 0.5 * h.front());
  EXPECT_EQ(r.report.flipped, 0);
  EXPECT_DOUBLE_EQ(r.report.energy, h.back());
  EXPECT_EQ(blend::solvers::uv_distortion(m.V, m.F, r.uv).flipped, 0);
}

TEST(ArapParam, AndersonConvergesInFewerIterationsWithoutFlips) {
  for (int res : {33, 65}) {
    const VF m = bumpy_sphere_patch(res);
    ArapParamOptions o{.max_iterations = 500, .relative_tolerance = 1e-9};
    const auto plain = arap_parameterize(m.V, m.F, o);
    o.anderson = 5;
    const auto fast = arap_parameterize(m.V, m.F, o);
    ASSERT_TRUE(plain.report.converged);
    ASSERT_TRUE(fast.report.converged);
    EXPECT_EQ(plain.report.anderson_accepted + plain.report.anderson_rejected, 0);
    EXPECT_GT(fast.report.anderson_accepted, 0);
    EXPECT_LT(fast.report.iterations, plain.report.iterations)
        << "plain " << plain.report.iterations << ", Anderson " << fast.report.iterations;
    // Same minimum (the energy is flat there, so compare energies tightly
    // and the maps loosely), no flips, energy never rises.
    EXPECT_LE(fast.report.energy, plain.report.energy * (1.0 + 1e-5));
    EXPECT_EQ(fast.report.flipped, 0);
    EXPECT_GT(min_signed_area(m.F, fast.uv), 0.0);
    const auto& h = fast.report.energy_history;
    for (std::size_t k = 1; k < h.size(); ++k) EXPECT_LE(h[k], h[k - 1]) << "iteration " << k;
    std::printf("res %d: plain %d iterations (E %.6g), Anderson %d (E %.6g, %d taken, %d refused)\n",
                res, plain.report.iterations, plain.report.energy, fast.report.iterations,
                fast.report.energy, fast.report.anderson_accepted, fast.report.anderson_rejected);
  }
}

TEST(ArapParam, AndersonKeepsAStronglyDistortedPatchInjective) {
  const VF m = tall_bumps();
  const auto r = arap_parameterize(m.V, m.F, {.max_iterations = 300, .anderson = 5});
  std::printf("tall bumps, Anderson: %d taken, %d refused, %d iterations, %d limited\n",
              r.report.anderson_accepted, r.report.anderson_rejected, r.report.iterations,
              r.report.limited_steps);
  EXPECT_GT(r.report.anderson_accepted + r.report.anderson_rejected, 0);
  // Against the flip barrier the extrapolation is refused 3 times in a row;
  // then the solve goes on plain: fewer attempts than iterations after the
  // first (which has no history).
  EXPECT_EQ(r.report.anderson_rejected, 3);
  EXPECT_LT(r.report.anderson_accepted + r.report.anderson_rejected, r.report.iterations - 1);
  // It ends where the plain iteration ends (both stop at the barrier).
  const auto plain = arap_parameterize(m.V, m.F, {.max_iterations = 300});
  EXPECT_LE(r.report.energy, plain.report.energy * (1.0 + 1e-5));
  EXPECT_EQ(r.report.flipped, 0);
  EXPECT_GT(min_signed_area(m.F, r.uv), 0.0);
  const auto& h = r.report.energy_history;
  for (std::size_t k = 1; k < h.size(); ++k) EXPECT_LE(h[k], h[k - 1]) << "iteration " << k;
}

TEST(ArapParam, AndersonResultDoesNotDependOnThreadCount) {
  const VF m = bumpy_sphere_patch(65);
  const auto r1 = arap_parameterize(m.V, m.F, {.max_iterations = 30, .threads = 1, .anderson = 4});
  const auto r2 = arap_parameterize(m.V, m.F, {.max_iterations = 30, .threads = 2, .anderson = 4});
  EXPECT_EQ(r1.report.energy_history, r2.report.energy_history);
  EXPECT_EQ((r1.uv - r2.uv).cwiseAbs().maxCoeff(), 0.0);
}

TEST(ArapParam, LineSearchKeepsAStronglyDistortedPatchInjective) {
  const VF m = tall_bumps();
  const auto r = arap_parameterize(m.V, m.F, {.max_iterations = 300});
  EXPECT_GT(r.report.limited_steps, 0);
  EXPECT_EQ(r.report.flipped, 0);
  EXPECT_GT(min_signed_area(m.F, r.uv), 0.0);
  std::printf("tall bumps: %d iterations, %d limited steps, min step %.3g, E %.4g -> %.4g\n",
              r.report.iterations, r.report.limited_steps, r.report.min_step,
              r.report.initial_energy, r.report.energy);
}

TEST(ArapParam, ResultDoesNotDependOnThreadCount) {
  const VF m = bumpy_sphere_patch(65);  // 8192 triangles: two parallel blocks
  ASSERT_GT(m.F.rows(), 4096);
  const auto r1 = arap_parameterize(m.V, m.F, {.max_iterations = 30, .threads = 1});
  const auto r2 = arap_parameterize(m.V, m.F, {.max_iterations = 30, .threads = 2});
  EXPECT_EQ(r1.report.iterations, r2.report.iterations);
  EXPECT_EQ(r1.report.energy_history, r2.report.energy_history);  // bit-identical
  EXPECT_EQ((r1.uv - r2.uv).cwiseAbs().maxCoeff(), 0.0);
}

TEST(ArapParam, StartComputedAlongsidePrecomputeIsTheSameAndTimedOnce) {
  const VF m = bumpy_sphere_patch(25);
  for (ArapInit init : {ArapInit::tutte, ArapInit::lscm}) {
    ArapParameterizer on_demand, alongside;
    on_demand.precompute(m.V, m.F, {.init = init, .max_iterations = 0, .threads = 1});
    alongside.precompute(m.V, m.F, {.init = init, .max_iterations = 0, .threads = 2});
    const blend::Timer t0;
    MatX2 a = on_demand.initialize();
    const double wall =
        t0.seconds();
    MatX2 b = alongside.initialize();
    EXPECT_EQ(a, b) << to_string(init);  // bit for bit
    const auto ra = on_demand.solve(a), rb = alongside.solve(b);
    EXPECT_EQ(ra.init_used, rb.init_used);
    EXPECT_EQ(ra.init_flipped, rb.init_flipped);
    // The start's own time, counted once: within the call that computed it.
    EXPECT_GT(ra.init_seconds, 0.0);
    EXPECT_LE(ra.init_seconds, wall) << to_string(init);
  }
}

TEST(ArapParam, StatefulTierReusesTheFactorization) {
  const VF m = bumpy_sphere_patch(17);
  ArapParameterizer p;
  EXPECT_FALSE(p.ready());
  p.precompute(m.V, m.F, {.max_iterations = 5});
  ASSERT_TRUE(p.ready());
  EXPECT_EQ(p.boundary().size(), 64u);
  MatX2 uv = p.initialize();
  const auto a = p.solve(uv);
  EXPECT_EQ(a.iterations, 5);
  EXPECT_EQ(a.stop, ArapStop::max_iterations);
  EXPECT_FALSE(a.converged);
  const auto b = p.solve(uv);  // continue from where it stopped
  EXPECT_LE(b.initial_energy, a.energy * (1 + 1e-12));
  EXPECT_DOUBLE_EQ(b.initial_energy, a.energy);
  // Zero iterations: the initial map comes back untouched.
  ArapParameterizer q;
  q.precompute(m.V, m.F, {.max_iterations = 0});
  MatX2 u0 = q.initialize();
  const MatX2 copy = u0;
  const auto c = q.solve(u0);
  EXPECT_EQ(c.iterations, 0);
  EXPECT_EQ((u0 - copy).cwiseAbs().maxCoeff(), 0.0);
}

TEST(ArapParam, DistortionOfTheIdentityMapIsZero) {
  const VF m = support(blend::synth::SupportKind::flat, 9);
  const MatX2 uv = m.V.leftCols(2);
  const auto d = blend::solvers::uv_distortion(m.V, m.F, uv);
  EXPECT_EQ(d.flipped, 0);
  EXPECT_NEAR(d.area_max, 1.0, 1e-12);
  EXPECT_NEAR(d.conformal_max, 1.0, 1e-12);
  EXPECT_NEAR(d.symmetric_dirichlet, 4.0, 1e-12);
  EXPECT_LE(d.angle_error_deg_max, 1e-10);
  EXPECT_LE(d.edge_length_error_max, 1e-12);
  // A uniform scale by 2 has area distortion 4 and no angle distortion.
  const auto d2 = blend::solvers::uv_distortion(m.V, m.F, MatX2(2.0 * uv));
  EXPECT_NEAR(d2.area_max, 4.0, 1e-12);
  EXPECT_NEAR(d2.conformal_mean, 1.0, 1e-12);
  EXPECT_NEAR(d2.edge_length_error_max, 1.0, 1e-12);
}

TEST(ArapParam, RejectsMeshesThatAreNotDisks) {
  const VF tube = from_mesh(blend::synth::cylinder({.n_around = 12, .n_along = 4}));
  try {
    arap_parameterize(tube.V, tube.F);
    FAIL() << "expected SolverError";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("not a topological disk (2 boundary loops"),
              std::string::npos)
        << e.what();
  }
  const VF sphere = from_mesh(blend::test::icosphere(1));
  EXPECT_THROW(arap_parameterize(sphere.V, sphere.F), SolverError);
}

TEST(ArapParam, RejectsInvalidInput) {
  VF m = support(blend::synth::SupportKind::flat, 5);
  {
    MatX3int F = m.F;
    F(3, 1) = 1000;
    EXPECT_THROW(arap_parameterize(m.V, F), SolverError);
  }
  {
    MatX3d V = m.V;
    V.row(m.F(2, 1)) = V.row(m.F(2, 0));  // collapses triangle 2 (and neighbours)
    try {
      arap_parameterize(V, m.F);
      FAIL();
    } catch (const SolverError& e) {
      EXPECT_NE(std::string(e.what()).find("degenerate"), std::string::npos) << e.what();
    }
  }
  {
    MatX3d V = m.V;
    V(0, 0) = std::nan("");
    EXPECT_THROW(arap_parameterize(V, m.F), SolverError);
  }
  {
    MatX3d V(m.V.rows() + 1, 3);  // an isolated vertex
    V << m.V, 5.0, 5.0, 0.0;
    EXPECT_THROW(arap_parameterize(V, m.F), SolverError);
  }
  EXPECT_THROW(arap_parameterize(m.V, m.F, {.step_fraction = 1.0}), SolverError);
  EXPECT_THROW(arap_parameterize(m.V, m.F, {.anderson = -1}), SolverError);
  EXPECT_THROW(arap_parameterize(m.V, m.F, {.anderson = 51}), SolverError);
  EXPECT_THROW(arap_parameterize(m.V, m.F, {.max_iterations = -1}), SolverError);
  EXPECT_THROW(arap_parameterize(m.V, m.F, {.backend = "nope"}), SolverError);
  // solve() refuses a start with a flipped triangle.
  ArapParameterizer p;
  EXPECT_THROW(p.initialize(), SolverError);
  p.precompute(m.V, m.F);
  MatX2 uv = m.V.leftCols(2);
  uv.col(0) *= -1.0;  // mirror image
  EXPECT_THROW(p.solve(uv), SolverError);
  MatX2 wrong(3, 2);
  EXPECT_THROW(p.solve(wrong), SolverError);
}

}  // namespace
