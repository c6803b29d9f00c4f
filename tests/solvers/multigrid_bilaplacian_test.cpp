// Tests of multigrid for the fourth-order system of the thin-plate fill,
// Q_ff = (L M⁻¹ L)_ff: smoothed aggregation with a near-null space
// (solvers/multigrid/multigrid.h: set_near_null_space, polynomial_near_null,
// the implicit smoothed prolongation, the K-cycle) and the split solver's
// residual replacement and boundary correction
// (solvers/multigrid/split_bilaplacian.h), against cholmod.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "multigrid_support.h"
#include "solvers/multigrid/split_bilaplacian.h"

namespace blend {
namespace {

using namespace multigrid_test;  // the shared systems and measures

TEST(Multigrid, SplitSolverReplacesTheRecurrenceResidual) {
  // With residual_replacement = k the recurrence residual is recomputed as
  // b − Q x every k outer iterations: a solve stopped after k iterations
  // then records, as its last history entry, exactly the true residual
  // that the frame reports. Either way the solve converges to cholmod's
  // answer; a negative period is refused.
  const Mesh& mesh = meshes()[0].mesh;
  const std::vector<int> free = complement(mesh.n_vertices(), fixed_set(mesh, 2));
  const SpMat K = submatrix(SpMat(-cotan_laplacian(mesh)), free, free);
  const Eigen::VectorXd mass = mass_diagonal(mesh)(free);
  const SpMat Q = submatrix(bilaplacian(mesh), free, free);
  const Eigen::MatrixXd B = rhs3(mesh)(free, Eigen::all);
  auto ref = solvers::make_linear_solver("cholmod");
  ref->compute(Q);
  const Eigen::MatrixXd Xref = ref->solve(B);
  for (int period : {0, 3}) {
    solvers::SplitBiLaplacianOptions so;
    so.residual_replacement = period;
    LinearSolverOptions stop = tight();
    stop.max_iterations = 6;
    solvers::SplitBiLaplacianSolver cut(stop, K, mass, std::nullopt, so);
    cut.compute(Q);
    const Eigen::MatrixXd Xc = cut.solve(B.col(0));
    ASSERT_FALSE(cut.last_report().converged);
    const double last = cut.residual_history()[0].back();
    // The frame's true residual, from the solver's own copy of Q (the
    // test's Q differs from it in the last bits: its upper triangle).
    const double truth = cut.last_report().relative_residual;
    EXPECT_NEAR(truth, true_residual(Q, Xc, B.col(0)), 1e-12 * truth);
    std::printf(
        "[mg] split, replacement every %d: after 6 iterations recurrence %.17e, true %.17e\n",
        period, last, truth);
    // Without replacement the recurrence drifts farther than that.
    if (period > 0) EXPECT_NEAR(last, truth, 1e-15 * truth);
    solvers::SplitBiLaplacianSolver full(tight(), K, mass, std::nullopt, so);
    full.compute(Q);
    const Eigen::MatrixXd X = full.solve(B);
    EXPECT_TRUE(full.last_report().converged) << period;
    EXPECT_LT(rel_error(X, Xref), 1e-4) << period;
  }
  solvers::SplitBiLaplacianOptions bad;
  bad.residual_replacement = -1;
  EXPECT_THROW(solvers::SplitBiLaplacianSolver(tight(), K, mass, std::nullopt, bad),
               solvers::SolverError);
  bad = {};
  bad.boundary_aggregate = 0;
  EXPECT_THROW(solvers::SplitBiLaplacianSolver(tight(), K, mass, std::nullopt, bad),
               solvers::SolverError);
  // set_boundary: the coupling's rows must be K's, one positive mass per
  // fixed vertex.
  const std::vector<int> known = fixed_set(mesh, 2);
  const SpMat Lfk = submatrix(cotan_laplacian(mesh), free, known);
  const Eigen::VectorXd mk = mass_diagonal(mesh)(known);
  solvers::SplitBiLaplacianSolver s(tight(), K, mass);
  EXPECT_THROW(s.set_boundary(SpMat(Lfk.topRows(10)), mk), solvers::SolverError);
  EXPECT_THROW(s.set_boundary(Lfk, Eigen::VectorXd(mk.head(3))), solvers::SolverError);
  Eigen::VectorXd negative = mk;
  negative[0] = -1.0;
  EXPECT_THROW(s.set_boundary(Lfk, negative), solvers::SolverError);
  SpMat not_finite = Lfk;
  not_finite.valuePtr()[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(s.set_boundary(not_finite, mk), solvers::SolverError);
  // Accepted after factor() too: the correction is built at once.
  s.compute(Q);
  const int plain = (s.solve(B), s.last_report().iterations);
  s.set_boundary(Lfk, mk);
  EXPECT_GT(s.boundary_columns(), 0);
  const Eigen::MatrixXd Xb = s.solve(B);
  EXPECT_TRUE(s.last_report().converged);
  EXPECT_LT(rel_error(Xb, Xref), 1e-4);
  EXPECT_LT(s.last_report().iterations, plain);
  std::printf("[mg] split on plane100: %d outer iterations, %d with the boundary correction\n",
              plain, s.last_report().iterations);
}

// ---- near-null spaces: multigrid on the bi-Laplacian itself -------------------

TEST(NearNullSpace, TentativeProlongationIsOrthonormalAndSpansTheVectors) {
  // Without prolongation smoothing P_0 is the tentative prolongation: the
  // aggregates are disjoint and Gram–Schmidt runs inside each, so its
  // columns are orthonormal and every near-null vector lies in its range.
  solvers::AggregationOptions plain;
  plain.prolongation_damping = 0.0;
  for (int which : {0, 1}) {  // plane (z ≡ 0: at most 3 per aggregate), sphere
    const Mesh& mesh = meshes()[static_cast<std::size_t>(which)].mesh;
    const SpMat A = screened(mesh, 100.0);
    const Eigen::MatrixXd N = solvers::polynomial_near_null(Eigen::MatrixXd(points(mesh)), 1);
    const SpMat P = solvers::aggregation_hierarchy(A, N, plain).prolongations.at(0);
    const SpMat S = solvers::aggregation_hierarchy(A, plain).prolongations.at(0);  // scalar
    const Eigen::Index aggregates = S.cols();
    const Eigen::MatrixXd PtP = Eigen::MatrixXd(SpMat(P.transpose() * P));
    EXPECT_LT((PtP - Eigen::MatrixXd::Identity(P.cols(), P.cols())).cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::MatrixXd back = P * (P.transpose() * N);
    EXPECT_LT((back - N).norm() / N.norm(), 1e-12);
    if (which == 0) {
      EXPECT_LE(P.cols(), 3 * aggregates);  // z is dropped everywhere
      EXPECT_GE(P.cols(), 3 * aggregates * 95 / 100);
    } else {
      EXPECT_LE(P.cols(), 4 * aggregates);
      EXPECT_GT(P.cols(), 3 * aggregates);  // curved: z adds an unknown
    }
    // With the constant alone the block path builds the scalar aggregation:
    // the same aggregates, each column the normalised indicator.
    const SpMat P1 = solvers::aggregation_hierarchy(
                         A, Eigen::MatrixXd::Ones(A.rows(), 1), plain).prolongations.at(0);
    ASSERT_EQ(P1.cols(), aggregates);
    for (Eigen::Index c = 0; c < aggregates; ++c) {
      const double size = S.col(c).sum();  // indicator of aggregate c
      EXPECT_LT((Eigen::VectorXd(P1.col(c)) * std::sqrt(size) - Eigen::VectorXd(S.col(c))).norm(),
                1e-12)
          << "column " << c;
    }
  }
}

/// The constrained bi-Laplacian Q_ff of meshes()[which] (two rings fixed),
/// its right-hand sides and cholmod's solution.
struct QffProblem {
  const Mesh* mesh = nullptr;
  std::vector<int> free;
  SpMat Q;
  Eigen::MatrixXd B, Xref;
};

QffProblem qff_problem(int which) {
  QffProblem p;
  p.mesh = &meshes()[static_cast<std::size_t>(which)].mesh;
  p.free = complement(p.mesh->n_vertices(), fixed_set(*p.mesh, 2));
  p.Q = submatrix(bilaplacian(*p.mesh), p.free, p.free);
  p.B = rhs3(*p.mesh)(p.free, Eigen::all);
  auto ref = solvers::make_linear_solver("cholmod");
  ref->compute(p.Q);
  p.Xref = ref->solve(p.B);
  return p;
}

TEST(NearNullSpace, BiLaplacianConvergesOnQffWithLinearFunctions) {
  // The constrained bi-Laplacian (two rings fixed) solved by mg-pcg on Q_ff
  // itself: with only the constant, the coarse levels miss the locally
  // linear functions (near-zero bi-Laplacian energy) and more than twice
  // the iterations are needed; with [1 x y z] it converges in tens.
  for (int which : {0, 2}) {  // plane100, bump_cylinder100
    const auto& [mesh_ptr, free, Q, B, Xref] = qff_problem(which);
    const Mesh& mesh = *mesh_ptr;
    LinearSolverOptions o = tight();
    o.max_iterations = 1000;
    MultigridSolver constant(o, {.pcg = true});
    constant.compute(Q);
    constant.solve(B);
    MultigridSolver linear(o, {.pcg = true});
    linear.set_near_null_space(solvers::polynomial_near_null(positions(mesh, free), 1));
    EXPECT_EQ(linear.near_null_space().cols(), 4);
    linear.compute(Q);
    const Eigen::MatrixXd X = linear.solve(B);
    const solvers::SolveReport& r = linear.last_report();
    std::printf(
        "[mg] bi-Laplacian on Q_ff, %s: constant %d iterations, [1 x y z] %d (error %.1e)\n",
        meshes()[static_cast<std::size_t>(which)].name.c_str(), constant.last_report().iterations,
        r.iterations, rel_error(X, Xref));
    EXPECT_TRUE(r.converged);
    EXPECT_LE(r.iterations, 60);
    EXPECT_LT(2 * r.iterations, constant.last_report().iterations);
    EXPECT_LE(true_residual(Q, X, B), kTol);
    EXPECT_LT(rel_error(X, Xref), 1e-5);
    // The fourth-order options (what the thin-plate uses): larger aggregates
    // and the K-cycle; the same answer with less memory.
    MultigridSolver fourth(o, solvers::fourth_order_multigrid_options());
    fourth.set_near_null_space(linear.near_null_space());
    fourth.compute(Q);
    const Eigen::MatrixXd Xf = fourth.solve(B);
    std::printf("[mg]   fourth-order options: %d iterations, %.0f%% of the memory\n",
                fourth.last_report().iterations,
                100.0 * static_cast<double>(fourth.memory_bytes()) /
                    static_cast<double>(linear.memory_bytes()));
    EXPECT_TRUE(fourth.last_report().converged);
    EXPECT_LE(fourth.last_report().iterations, 120);
    EXPECT_LT(rel_error(Xf, Xref), 1e-5);
    EXPECT_LT(fourth.memory_bytes(), linear.memory_bytes());
    // Renumbering off: another aggregation, the same answer.
    MultigridSolver plain_order(o, {.pcg = true, .reorder = false});
    plain_order.set_near_null_space(linear.near_null_space());
    plain_order.compute(Q);
    const Eigen::MatrixXd Xp = plain_order.solve(B);
    EXPECT_TRUE(plain_order.last_report().converged);
    EXPECT_LT(rel_error(Xp, Xref), 1e-5);
  }
}

TEST(NearNullSpace, KCycleNeedsFewerIterationsOnTheBiLaplacian) {
  // The K-cycle's Krylov coarse corrections make up for the weak two-level
  // convergence of the fourth-order system: on Q_ff with [1 x y z] and the
  // fourth-order aggregation it needs far fewer iterations than the
  // V-cycle, stand-alone and under (flexible) CG, with the same answer.
  for (int which : {0, 2}) {  // plane100, bump_cylinder100
    const auto& [mesh_ptr, free, Q, B, Xref] = qff_problem(which);
    const Mesh& mesh = *mesh_ptr;
    const Eigen::MatrixXd N = solvers::polynomial_near_null(positions(mesh, free), 1);
    LinearSolverOptions o = tight();
    o.max_iterations = 1000;
    for (bool pcg : {true, false}) {
      int its[2] = {0, 0};
      for (auto cycle : {solvers::MultigridCycle::V, solvers::MultigridCycle::K}) {
        MultigridOptions mo = solvers::fourth_order_multigrid_options(pcg);
        mo.cycle = cycle;
        MultigridSolver mg(o, mo);
        mg.set_near_null_space(N);
        mg.compute(Q);
        const Eigen::MatrixXd X = mg.solve(B);
        const bool k = cycle == solvers::MultigridCycle::K;
        ASSERT_TRUE(mg.last_report().converged) << "pcg " << pcg << " K " << k;
        EXPECT_LE(true_residual(Q, X, B), kTol);
        EXPECT_LT(rel_error(X, Xref), 1e-5);
        ASSERT_GE(mg.level_sizes().size(), 3u) << "the K-cycle needs an intermediate level";
        its[k ? 1 : 0] = mg.last_report().iterations;
      }
      std::printf("[mg] Q_ff %s, %s: V-cycle %d, K-cycle %d iterations\n",
                  meshes()[static_cast<std::size_t>(which)].name.c_str(),
                  pcg ? "mg-pcg" : "multigrid", its[0], its[1]);
      EXPECT_LT(4 * its[1], 3 * its[0]) << "pcg " << pcg;
    }
  }
}

TEST(NearNullSpace, ImplicitProlongationEqualsTheStoredOne) {
  // The solver applies P = T − ω D⁻¹ A T through A; the same hierarchy with
  // P stored (aggregation_hierarchy handed over as a geometric one) must
  // give the same cycle up to rounding.
  const Mesh& mesh = meshes()[2].mesh;  // bump cylinder
  const std::vector<int> free = complement(mesh.n_vertices(), fixed_set(mesh, 2));
  const SpMat Q = submatrix(bilaplacian(mesh), free, free);
  const Eigen::MatrixXd B = rhs3(mesh)(free, Eigen::all);
  const Eigen::MatrixXd N = solvers::polynomial_near_null(positions(mesh, free), 1);
  MultigridSolver implicit_p(tight(), {.pcg = true, .reorder = false});
  implicit_p.set_near_null_space(N);
  implicit_p.compute(Q);
  const Eigen::MatrixXd Xi = implicit_p.solve(B);
  MultigridSolver stored(tight(), {.pcg = true}, solvers::aggregation_hierarchy(Q, N));
  stored.compute(Q);
  const Eigen::MatrixXd Xs = stored.solve(B);
  EXPECT_EQ(implicit_p.level_sizes(), stored.level_sizes());
  EXPECT_NEAR(implicit_p.operator_complexity(), stored.operator_complexity(), 1e-12);
  EXPECT_LE(std::abs(implicit_p.last_report().iterations - stored.last_report().iterations), 1);
  EXPECT_LT(rel_error(Xi, Xs), 1e-7);
  // The first cycles' residuals agree to rounding.
  const auto& hi = implicit_p.residual_history()[0];
  const auto& hs = stored.residual_history()[0];
  for (std::size_t q = 0; q < 5 && q < hi.size() && q < hs.size(); ++q) {
    EXPECT_NEAR(hi[q], hs[q], 1e-9 * hs[0]) << "iteration " << q;
  }
  // And it holds less: no smoothed prolongation.
  EXPECT_LT(implicit_p.memory_bytes(), stored.memory_bytes());
}

TEST(NearNullSpace, ErrorsAndBackendsThatIgnoreIt) {
  const Mesh& mesh = meshes()[0].mesh;
  const SpMat A = screened(mesh, 1.0);
  MultigridSolver s(tight(), {.pcg = true});
  s.set_near_null_space(Eigen::MatrixXd::Ones(A.rows() - 1, 2));
  try {
    s.compute(A);
    FAIL() << "no SolverError for a near-null space of the wrong size";
  } catch (const solvers::SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("near-null"), std::string::npos) << e.what();
  }
  Eigen::MatrixXd nan = Eigen::MatrixXd::Ones(A.rows(), 2);
  nan(3, 1) = std::nan("");
  EXPECT_THROW(s.set_near_null_space(nan), solvers::SolverError);
  EXPECT_THROW(solvers::aggregation_hierarchy(A, Eigen::MatrixXd::Ones(3, 1)),
               solvers::SolverError);
  solvers::AggregationOptions bad;
  bad.null_tolerance = 1.0;
  EXPECT_THROW(solvers::aggregation_hierarchy(A, bad), solvers::SolverError);
  // polynomial_near_null: 4 or 10 columns, centred and scaled into [-1, 1].
  const Eigen::MatrixXd V = Eigen::MatrixXd(points(mesh)).array() * 3.0 + 7.0;
  const Eigen::MatrixXd N1 = solvers::polynomial_near_null(V, 1);
  const Eigen::MatrixXd N2 = solvers::polynomial_near_null(V, 2);
  ASSERT_EQ(N1.cols(), 4);
  ASSERT_EQ(N2.cols(), 10);
  EXPECT_EQ(N1.col(0).minCoeff(), 1.0);
  EXPECT_LT(N1.middleCols(1, 3).colwise().mean().cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(N1.middleCols(1, 3).cwiseAbs().maxCoeff(), 1.0, 1e-12);
  EXPECT_LT((N2.col(4) - N1.col(1).cwiseProduct(N1.col(1))).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((N2.col(7) - N1.col(1).cwiseProduct(N1.col(2))).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_THROW(solvers::polynomial_near_null(V, 3), solvers::SolverError);
  Eigen::MatrixXd Vbad = V;
  Vbad(2, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(solvers::polynomial_near_null(Vbad, 1), solvers::SolverError);
  // Backends without a use for it say so; a geometric multigrid ignores it.
  auto chol = solvers::make_linear_solver("cholmod");
  EXPECT_FALSE(solvers::uses_near_null_space(*chol));
  EXPECT_FALSE(solvers::set_near_null_space(*chol, N1));
  auto amg = solvers::make_linear_solver("mg-pcg");
  EXPECT_TRUE(solvers::uses_near_null_space(*amg));
  EXPECT_TRUE(solvers::set_near_null_space(*amg, N1));
  MultigridSolver geo(tight(), {}, hierarchy_of(0).prolongation);
  EXPECT_FALSE(solvers::uses_near_null_space(geo));
  EXPECT_FALSE(solvers::set_near_null_space(geo, N1));
  // Unknowns whose near-null rows are all zero: their aggregates keep no
  // vector (no coarse unknown, no coarse node); the smoother alone covers
  // them and the solve still agrees with cholmod.
  {
    const std::vector<int> free = complement(mesh.n_vertices(), fixed_set(mesh, 2));
    const SpMat Q = submatrix(bilaplacian(mesh), free, free);
    const Eigen::MatrixXd B = rhs3(mesh)(free, Eigen::all);
    Eigen::MatrixXd N = solvers::polynomial_near_null(positions(mesh, free), 1);
    const Eigen::Index cut = N.rows() / 10;
    N.topRows(cut).setZero();
    LinearSolverOptions o = tight();
    o.max_iterations = 1000;
    MultigridSolver holes(o, {.pcg = true, .reorder = false});
    holes.set_near_null_space(N);
    holes.compute(Q);
    MultigridSolver whole(o, {.pcg = true, .reorder = false});
    whole.set_near_null_space(solvers::polynomial_near_null(positions(mesh, free), 1));
    whole.compute(Q);
    EXPECT_LT(holes.level_sizes().at(1), whole.level_sizes().at(1));  // fewer coarse unknowns
    auto ref = solvers::make_linear_solver("cholmod");
    ref->compute(Q);
    const Eigen::MatrixXd X = holes.solve(B);
    EXPECT_TRUE(holes.last_report().converged) << holes.last_report().iterations;
    EXPECT_LT(rel_error(X, ref->solve(B)), 1e-5);
  }
}

}  // namespace
}  // namespace blend
