// ARAP + barrier parameterization (ParamEnergy::arap_barrier,
// solvers/deform/arap_param.h): it is the ARAP iteration where no triangle
// nears degeneracy, finds the isometry of a developable patch, and where the
// flip-free ARAP iteration is blocked it keeps every triangle positive while
// lowering the ARAP energy below the blocked result, monotonically, with
// the same bits for any thread count.
#include "solvers/deform/arap_param.h"
#include "tests/solvers/param_support.h"

#include <gtest/gtest.h>

#include <cmath>

#include "libblend/core/mesh.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

// A named namespace: the room's test files are compiled in batches (unity
// build), and the helpers' names repeat those of arap_param_test.cpp.
namespace arap_param_barrier_test {

using blend::solvers::arap_parameterize;
using blend::solvers::ArapParamOptions;
using blend::solvers::ArapStop;
using blend::solvers::MatX2;
using blend::solvers::MatX3d;
using blend::solvers::MatX3int;
using blend::solvers::ParamEnergy;
using blend::solvers::SolverError;

using blend::test::bumpy_sphere_patch;
using blend::test::from_mesh;
using blend::test::VF;


/// Tall bumps on a coarse grid: the ARAP global step wants to flip
/// triangles, the flip-free ARAP iteration stops `blocked`.
VF tall_bumps(int resolution = 33) {
  blend::synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.count = 2;
  o.amplitude = 0.6;
  o.sigma = 0.06;
  return from_mesh(blend::synth::bump_patch(o).mesh);
}

double min_area_ratio(const VF& m, const MatX2& uv) {
  const Eigen::VectorXd a = blend::solvers::signed_uv_areas(m.F, uv);
  double r = INFINITY;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    const Eigen::Vector3d p = m.V.row(m.F(t, 0)), q = m.V.row(m.F(t, 1)), s = m.V.row(m.F(t, 2));
    r = std::min(r, a[t] / (0.5 * (q - p).cross(s - p).norm()));
  }
  return r;
}

TEST(ArapParamBarrier, WithoutNearlyDegenerateTrianglesItIsTheArapIteration) {
  const VF m = bumpy_sphere_patch(33);
  ArapParamOptions o{.max_iterations = 60, .relative_tolerance = 1e-9, .barrier_area = 0.02};
  const auto arap = arap_parameterize(m.V, m.F, o);
  o.energy = ParamEnergy::arap_barrier;
  const auto barrier = arap_parameterize(m.V, m.F, o);
  // The barrier acts below an area ratio of 0.02; neither the start nor
  // the result (nor, with energies equal, any map between) gets there.
  blend::solvers::ArapParameterizer p;
  p.precompute(m.V, m.F, o);
  ASSERT_GT(min_area_ratio(m, p.initialize()), o.barrier_area);
  ASSERT_GT(min_area_ratio(m, barrier.uv), o.barrier_area);
  // The same steps; the right-hand sides are summed from M_t instead of R_t,
  // which the compiler may contract differently (round-off only).
  const auto& ha = arap.report.energy_history;
  const auto& hb = barrier.report.energy_history;
  ASSERT_EQ(ha.size(), hb.size());
  for (std::size_t k = 0; k < ha.size(); ++k) EXPECT_NEAR(hb[k], ha[k], 1e-12 * ha[k]) << k;
  EXPECT_LT((arap.uv - barrier.uv).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_EQ(barrier.report.arap_energy, barrier.report.energy);
  EXPECT_EQ(arap.report.arap_energy, arap.report.energy);
}

TEST(ArapParamBarrier, DevelopablePatchBecomesAnIsometry) {
  blend::synth::BumpOptions o;
  o.patch.resolution = 17;
  o.patch.size = 1.0;
  o.patch.support = blend::synth::SupportKind::cylinder;
  o.patch.support_radius = 0.8;
  o.count = 0;
  const auto p = blend::synth::bump_patch(o);
  const VF m{p.support, blend::faces(p.mesh)};
  const auto r = arap_parameterize(
      m.V, m.F, {.energy = ParamEnergy::arap_barrier, .relative_tolerance = 0.0});
  EXPECT_EQ(r.report.flipped, 0);
  EXPECT_LT(r.report.arap_energy, 1e-16);
  EXPECT_LT(blend::solvers::uv_distortion(m.V, m.F, r.uv).edge_length_error_max, 1e-6);
}

TEST(ArapParamBarrier, GoesOnWhereTheFlipFreeArapIterationIsBlocked) {
  const VF m = tall_bumps();
  const auto arap = arap_parameterize(m.V, m.F, {.max_iterations = 300});
  ASSERT_EQ(arap.report.stop, ArapStop::blocked);
  const auto r =
      arap_parameterize(m.V, m.F, {.energy = ParamEnergy::arap_barrier, .max_iterations = 300});
  EXPECT_TRUE(r.report.converged) << to_string(r.report.stop);
  EXPECT_EQ(r.report.flipped, 0);
  EXPECT_GT(min_area_ratio(m, r.uv), 0.0);
  // Lower ARAP energy than where the flip-free ARAP iteration stops.
  EXPECT_LT(r.report.arap_energy, arap.report.energy);
  const auto& h = r.report.energy_history;
  for (std::size_t k = 1; k < h.size(); ++k) EXPECT_LE(h[k], h[k - 1]) << "iteration " << k;
  std::printf("tall bumps: ARAP blocked at %.6g after %d iterations; ARAP + barrier %.6g "
              "(objective %.6g) after %d iterations, min step %.3g, %d shortened\n",
              arap.report.energy, arap.report.iterations, r.report.arap_energy, r.report.energy,
              r.report.iterations, r.report.min_step, r.report.limited_steps);
}

TEST(ArapParamBarrier, ResultDoesNotDependOnThreadCount) {
  const VF m = tall_bumps(65);  // more than one block of 4096 triangles and vertices
  ASSERT_GT(m.V.rows(), 4096);
  ArapParamOptions o{.energy = ParamEnergy::arap_barrier, .max_iterations = 40, .threads = 1};
  const auto r1 = arap_parameterize(m.V, m.F, o);
  o.threads = 2;
  const auto r2 = arap_parameterize(m.V, m.F, o);
  EXPECT_EQ(r1.report.energy_history, r2.report.energy_history);
  EXPECT_EQ((r1.uv - r2.uv).cwiseAbs().maxCoeff(), 0.0);
}

TEST(ArapParamBarrier, RejectsInvalidBarrierOptions) {
  const VF m = bumpy_sphere_patch(9);
  for (double w : {0.0, -1.0, static_cast<double>(INFINITY)}) {
    EXPECT_THROW(arap_parameterize(m.V, m.F, {.energy = ParamEnergy::arap_barrier,
                                              .barrier_weight = w}),
                 SolverError)
        << w;
  }
  for (double a : {0.0, 1.0, -0.5, static_cast<double>(NAN)}) {
    EXPECT_THROW(arap_parameterize(m.V, m.F, {.energy = ParamEnergy::arap_barrier,
                                              .barrier_area = a}),
                 SolverError)
        << a;
  }
}

}  // namespace arap_param_barrier_test
