// The transfer in two steps (prepare_transfer, then reconstruct per method)
// and backends registered from outside the library, selected by name.
#include <gtest/gtest.h>

#include "examples/counting_solver.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/transfer.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

struct StagedCase {
  Mesh base;
  synth::Patch patch;
};

StagedCase bumps_on_cylinder() {
  StagedCase c;
  c.base = synth::cylinder({.radius = 1.0, .height = 3.0, .n_around = 96, .n_along = 48});
  synth::BumpOptions o;
  o.patch.resolution = 21;
  o.patch.size = 0.8;
  o.count = 2;
  o.amplitude = 0.05;
  o.sigma = 0.05;
  o.patch.seed = 3;
  c.patch = synth::bump_patch(o);
  test::place(c.patch.mesh, {1.0, 0.0, 1.5}, {1, 0, 0}, {0, 1, 0}, 0.01);
  return c;
}

bool same_points(const Mesh& a, const Mesh& b) {
  return a.n_vertices() == b.n_vertices() && MatX3(points(a)) == MatX3(points(b));
}

}  // namespace

TEST(StagedTransfer, ReconstructOnAPreparationEqualsTheWholeTransferBitForBit) {
  const StagedCase c = bumps_on_cylinder();
  const PreparedTransfer p = prepare_transfer(c.patch.mesh, c.base);
  EXPECT_GT(p.seconds.prepare, 0.0);
  EXPECT_EQ(p.patch, &c.patch.mesh);
  for (const std::string method : {"arap", "biharmonic"}) {
    TransferOptions o;
    o.reconstruct.method = method;
    const TransferResult whole = transfer(c.patch.mesh, c.base, {}, o);
    const TransferResult staged = reconstruct(p, method);
    EXPECT_TRUE(same_points(whole.blended, staged.blended)) << method;
    EXPECT_EQ(staged.reconstruction.method, method);
    // The preparation's timings are carried, not re-measured.
    EXPECT_EQ(staged.seconds.segment, p.seconds.segment);
    EXPECT_EQ(staged.seconds.fit, p.seconds.fit);
  }
  // Two methods on one preparation differ (the preparation is not stale).
  EXPECT_FALSE(same_points(reconstruct(p, "arap").blended, reconstruct(p, "biharmonic").blended));
}

TEST(StagedTransfer, ReconstructReportsToTheProgressItIsGiven) {
  const StagedCase c = bumps_on_cylinder();
  std::vector<std::string> prepared_lines, lines;
  TransferOptions o;
  o.progress = [&](const std::string& l) { prepared_lines.push_back(l); };
  const PreparedTransfer p = prepare_transfer(c.patch.mesh, c.base, {}, o);
  const std::size_t before = prepared_lines.size();
  ReconstructOptions ro;
  ro.method = "biharmonic";
  const TransferResult r =
      reconstruct(p, ro, [&](const std::string& l) { lines.push_back(l); });
  // The lines went to the callback given, not to the preparation's.
  EXPECT_EQ(prepared_lines.size(), before);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front(), "reconstruct: method biharmonic");
  EXPECT_TRUE(same_points(r.blended, reconstruct(p, ro).blended));
}

TEST(StagedTransfer, ReconstructChecksItsOptions) {
  const StagedCase c = bumps_on_cylinder();
  const PreparedTransfer p = prepare_transfer(c.patch.mesh, c.base);
  ReconstructOptions bad;
  bad.arap.max_iterations = -3;
  try {
    reconstruct(p, bad);
    FAIL() << "no InvalidOption";
  } catch (const InvalidOption& e) {
    EXPECT_EQ(e.option(), "reconstruct.arap.max_iterations");
  }
  EXPECT_THROW(reconstruct(p, "none-such"), InvalidOption);
  EXPECT_THROW(reconstruct(PreparedTransfer{}, "arap"), InvalidInput);
}

// A backend from a static library outside libblend (examples/), registered
// by an explicit call, runs every stage when named in TransferOptions::solver,
// and gives what its inner backend gives.
TEST(StagedTransfer, ABackendRegisteredFromOutsideRunsEveryStage) {
  examples::register_counting_solver("test-counting-cholmod", "cholmod");
  examples::reset_counting_solver_calls("test-counting-cholmod");
  EXPECT_TRUE(solvers::linear_solver_info("test-counting-cholmod").direct);
  const StagedCase c = bumps_on_cylinder();
  TransferOptions counted, plain;
  counted.solver = "test-counting-cholmod";
  plain.solver = "cholmod";
  const TransferResult a = transfer(c.patch.mesh, c.base, {}, counted);
  const examples::SolverCalls calls = examples::counting_solver_calls("test-counting-cholmod");
  // Segmentation, its refinement, the thin-plate, two parameterizations and
  // the reconstruction each make at least one solver.
  EXPECT_GE(calls.created, 5);
  // Each factors its system, except the thin-plate's flattening when its
  // plane start is already within FitOptions::patch_energy_tolerance.
  const bool patch_iterated = a.fit.patch_uv.report.iterations > 0;
  EXPECT_GE(calls.factorizations, calls.created - (patch_iterated ? 0 : 1));
  EXPECT_GT(calls.solves, calls.created);
  const TransferResult b = transfer(c.patch.mesh, c.base, {}, plain);
  EXPECT_TRUE(same_points(a.blended, b.blended));
  EXPECT_TRUE(solvers::unregister_linear_solver("test-counting-cholmod"));
  EXPECT_THROW(transfer(c.patch.mesh, c.base, {}, counted), InvalidOption);
}

TEST(StagedTransfer, MultigridBackendsRunTheWholePipeline) {
  const StagedCase c = bumps_on_cylinder();
  TransferOptions direct;
  direct.solver = "cholmod";
  const TransferResult ref = transfer(c.patch.mesh, c.base, {}, direct);
  const double size = bounding_box_diagonal(c.patch.mesh);
  for (const std::string solver : {"multigrid", "mg-pcg"}) {
    TransferOptions o;
    o.solver = solver;
    const TransferResult r = transfer(c.patch.mesh, c.base, {}, o);
    ASSERT_EQ(r.blended.n_vertices(), ref.blended.n_vertices()) << solver;
    const double diff = (MatX3(points(r.blended)) - MatX3(points(ref.blended))).cwiseAbs().maxCoeff();
    EXPECT_LT(diff, 1e-3 * size) << solver;
    EXPECT_EQ(r.reconstruction.flipped_smooth_faces, 0) << solver;
  }
}
