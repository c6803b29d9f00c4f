// The initial maps of the ARAP parameterization and their fallbacks when a
// linear solve of the start does not converge.
#include <gtest/gtest.h>

#include <memory>

#include "libblend/core/mesh.h"
#include "libblend/synth/synth.h"
#include "solvers/deform/arap_param.h"
#include "solvers/linear/linear_solver.h"

using namespace blend::solvers;

namespace {

// A backend that solves exactly (ldlt) but reports every solve of a system
// with more than `max_ok` unknowns as not converged, as an iterative backend
// that ran out of iterations would; it counts its numeric factorizations in
// `*count` when given one, and refuses every one when max_ok < 0.
class UnconvergedAbove : public LinearSolver {
 public:
  UnconvergedAbove(Eigen::Index max_ok, const LinearSolverOptions& o, int* count = nullptr)
      : max_ok_(max_ok), count_(count), inner_(make_linear_solver("ldlt", o)) {}
  std::string name() const override { return "test-unconverged"; }
  void analyze(const SpMat& A) override {
    inner_->analyze(A);
    n_ = inner_->size();
  }
  void factor(const SpMat& A) override {
    if (count_) ++*count_;
    if (max_ok_ < 0) throw SolverError("test: refused to factor");
    inner_->factor(A);
    n_ = inner_->size();
  }
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) override {
    Eigen::MatrixXd X = inner_->solve(B);
    report_ = inner_->last_report();
    if (n_ > max_ok_) report_.converged = false;
    return X;
  }

 private:
  Eigen::Index max_ok_;
  int* count_;
  std::unique_ptr<LinearSolver> inner_;
};

}  // namespace

TEST(ArapParamInit, AnUnconvergedLscmSolveFallsBackToTutte) {
  blend::synth::BumpOptions o;
  o.patch.resolution = 13;
  o.patch.shape = blend::synth::PatchShape::disk;
  o.count = 1;
  const auto p = blend::synth::bump_patch(o);
  const MatX3d V = blend::points(p.mesh);
  const MatX3int F = blend::faces(p.mesh);
  const Eigen::Index n = V.rows();
  // LSCM's system has 2n − 4 unknowns, Tutte's and the global step's fewer
  // than n: only the LSCM solve is reported unconverged.
  register_linear_solver("test-unconverged", [n](const LinearSolverOptions& lo) {
    return std::make_unique<UnconvergedAbove>(n, lo);
  });
  const auto exact = arap_parameterize(V, F, {.init = ArapInit::lscm, .backend = "ldlt"});
  EXPECT_EQ(exact.report.init_used, ArapInit::lscm);
  const auto r = arap_parameterize(V, F, {.init = ArapInit::lscm, .backend = "test-unconverged"});
  EXPECT_EQ(r.report.init_requested, ArapInit::lscm);
  EXPECT_EQ(r.report.init_used, ArapInit::tutte);
  EXPECT_EQ(r.report.flipped, 0);
  EXPECT_TRUE(unregister_linear_solver("test-unconverged"));
}

/// A 17² patch with one bump: its plane projection distorts.
blend::synth::Patch single_bump_patch() {
  blend::synth::BumpOptions o;
  o.patch.resolution = 17;
  o.count = 1;
  return blend::synth::bump_patch(o);
}

TEST(ArapParamInit, APlaneStartWithinTheEnergyToleranceNeedsNoFactorization) {
  const auto p = single_bump_patch();
  const MatX3d V = blend::points(p.mesh);
  const MatX3int F = blend::faces(p.mesh);
  int factorizations = 0;
  register_linear_solver("test-counting", [&](const LinearSolverOptions& lo) {
    // A bound above every system here: every solve converges.
    return std::make_unique<UnconvergedAbove>(V.rows() * 4, lo, &factorizations);
  });
  // The bump makes the projection distort: its energy is the start's.
  ArapParameterizer full;
  full.precompute(V, F, {.init = ArapInit::plane, .energy_tolerance = 0.0,
                         .backend = "test-counting"});
  EXPECT_EQ(factorizations, 0);  // the projection solves nothing
  MatX2 uv = full.initialize();
  const MatX2 start = uv;
  const ArapParamReport iterated = full.solve(uv);
  EXPECT_EQ(factorizations, 1);
  ASSERT_GT(iterated.initial_energy, 0.0);
  EXPECT_GT(iterated.iterations, 0);
  EXPECT_LT(iterated.energy, iterated.initial_energy);

  // A tolerance above the start's energy: the start is the answer, and the
  // global system is never factored.
  factorizations = 0;
  ArapParameterizer quick;
  quick.precompute(V, F, {.init = ArapInit::plane,
                          .energy_tolerance = 2.0 * iterated.initial_energy,
                          .backend = "test-counting"});
  MatX2 uv2 = quick.initialize();
  const ArapParamReport r = quick.solve(uv2);
  EXPECT_EQ(factorizations, 0);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.stop, ArapStop::energy_tolerance);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(uv2, start);
  EXPECT_DOUBLE_EQ(r.initial_energy, iterated.initial_energy);
  EXPECT_TRUE(unregister_linear_solver("test-counting"));
}

TEST(ArapParamInit, APlaneStartsDeferredFactorizationFailsInSolve) {
  const auto p = single_bump_patch();
  register_linear_solver("test-refusing", [](const LinearSolverOptions& lo) {
    return std::make_unique<UnconvergedAbove>(-1, lo);
  });
  ArapParameterizer a;
  a.precompute(blend::points(p.mesh), blend::faces(p.mesh),
               {.init = ArapInit::plane, .energy_tolerance = 0.0, .backend = "test-refusing"});
  EXPECT_TRUE(a.ready());  // nothing factored yet
  MatX2 uv = a.initialize();
  try {
    a.solve(uv);
    FAIL() << "no SolverError";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("global system factorization failed"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(unregister_linear_solver("test-refusing"));
}
