// Tests of the surface multigrid on Laplacian-like systems:
// solvers/multigrid/multigrid.h (cycles, smoother, aggregation, restriction,
// renumbering, directly factored components) and libblend/core/hierarchy.h
// (decimation + projection prolongation), on the three systems
//   screened Laplacian      A = M − tL
//   constrained Laplacian   −L with fixed vertices (ARAP global step)
//   constrained bi-Laplacian L M⁻¹ L with fixed vertices (thin-plate fill)
// against cholmod, on generated meshes and camelhead.off. The fourth-order
// machinery (near-null spaces, the split solver's options) is tested in
// multigrid_bilaplacian_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include "libblend/core/errors.h"
#include "multigrid_support.h"
#include "solvers/multigrid/split_bilaplacian.h"

namespace blend {
namespace {

using namespace multigrid_test;  // the shared systems and measures

// ---- hierarchy -----------------------------------------------------------------

TEST(Hierarchy, ProlongationRowsAreBarycentric) {
  const Mesh& mesh = meshes()[1].mesh;  // sphere
  const MeshHierarchy& h = hierarchy_of(1);
  ASSERT_GE(h.prolongation.levels(), 3);
  EXPECT_EQ(h.prolongation.fine_size(), static_cast<Eigen::Index>(mesh.n_vertices()));
  EXPECT_LE(h.level_vertices.back(), 500);
  for (std::size_t l = 0; l < h.prolongation.prolongations.size(); ++l) {
    const SpMat& P = h.prolongation.prolongations[l];
    const double ratio = static_cast<double>(P.cols()) / static_cast<double>(P.rows());
    EXPECT_GT(ratio, 0.15) << "level " << l;
    EXPECT_LT(ratio, 0.40) << "level " << l;
    const Eigen::VectorXd rows = P * Eigen::VectorXd::Ones(P.cols());
    EXPECT_LT((rows.array() - 1.0).abs().maxCoeff(), 1e-12) << "rows sum to 1";
    EXPECT_GE(P.coeffs().minCoeff(), 0.0);
    // Every coarse vertex is used (Galerkin operator non-singular).
    const Eigen::VectorXd cols = Eigen::RowVectorXd::Ones(P.rows()) * P;
    EXPECT_GT(cols.minCoeff(), 0.0);
  }
  // Coarse positions prolongate to near the fine surface (sphere radius 1).
  const SpMat& P0 = h.prolongation.prolongations[0];
  const MatX3 Vp = P0 * MatX3(points(h.coarse[0]));
  const Eigen::VectorXd r = Vp.rowwise().norm();
  EXPECT_GT(r.minCoeff(), 0.95);
  EXPECT_LE(r.maxCoeff(), 1.0 + 1e-12);
}

TEST(Hierarchy, RejectsBadInput) {
  EXPECT_THROW(build_hierarchy(Mesh{}), InvalidInput);
  EXPECT_THROW(build_hierarchy(test::grid(4, 4), {.ratio = 1.5}), InvalidInput);
  EXPECT_THROW(build_hierarchy(test::grid(4, 4), {.coarsest_vertices = 1}), InvalidInput);
  // A mesh already below the coarsest size has one level.
  const MeshHierarchy h = build_hierarchy(test::grid(4, 4));
  EXPECT_EQ(h.prolongation.levels(), 1);
}

TEST(Hierarchy, RestrictionDropsUnsupportedCoarseUnknowns) {
  const MeshHierarchy& h = hierarchy_of(0);  // plane
  const std::vector<int> known = fixed_set(meshes()[0].mesh, 3);
  const std::vector<int> free = complement(h.prolongation.fine_size(), known);
  const solvers::MultigridHierarchy r = solvers::restrict_hierarchy(h.prolongation, free);
  ASSERT_GE(r.levels(), 2);
  EXPECT_EQ(r.fine_size(), static_cast<Eigen::Index>(free.size()));
  for (const SpMat& P : r.prolongations) {
    const Eigen::VectorXd cols = Eigen::RowVectorXd::Ones(P.rows()) * P;
    EXPECT_GT(cols.minCoeff(), 0.0);
  }
  EXPECT_LT(r.prolongations[0].cols(), h.prolongation.prolongations[0].cols());
  EXPECT_THROW(solvers::restrict_hierarchy(h.prolongation, {0, 0}), solvers::SolverError);
  EXPECT_THROW(solvers::restrict_hierarchy(h.prolongation, {-1}), solvers::SolverError);
}

// ---- the three systems vs cholmod ------------------------------------------------

class Systems : public ::testing::TestWithParam<std::size_t> {
 protected:
  void SetUp() override {
    if (GetParam() >= meshes().size()) GTEST_SKIP() << "camelhead.off not found (set BLEND_DATA)";
  }
  const NamedMesh& nm() const { return meshes()[GetParam()]; }
};

std::string mesh_name(const ::testing::TestParamInfo<std::size_t>& info) {
  static const char* names[] = {"plane100", "sphere5", "bump_cylinder100", "camelhead"};
  return names[info.param];
}

INSTANTIATE_TEST_SUITE_P(Meshes, Systems, ::testing::Values(0u, 1u, 2u, 3u), mesh_name);

TEST_P(Systems, ScreenedLaplacianAgreesWithCholmod) {
  const SpMat A = screened(nm().mesh, 100.0);
  const Eigen::MatrixXd B = rhs3(nm().mesh);
  auto direct = solvers::make_linear_solver("cholmod");
  direct->compute(A);
  const Eigen::MatrixXd ref = direct->solve(B);
  std::vector<std::unique_ptr<solvers::LinearSolver>> mgs;
  mgs.push_back(solvers::make_linear_solver("multigrid", tight()));
  mgs.push_back(solvers::make_linear_solver("mg-pcg", tight()));
  mgs.push_back(make_geometric_multigrid(hierarchy_of(GetParam()), {}, tight()));
  mgs.push_back(make_geometric_multigrid(hierarchy_of(GetParam()), {}, tight(), {.pcg = true}));
  for (auto& s : mgs) {
    s->compute(A);
    const Eigen::MatrixXd X = s->solve(B);
    const solvers::SolveReport& r = s->last_report();
    const auto* mg = dynamic_cast<const MultigridSolver*>(s.get());
    const std::string label = s->name() + (mg->geometric() ? "/geo" : "/amg");
    print("screened t=100h^2", nm().name, label, r, rel_error(X, ref));
    EXPECT_TRUE(r.converged) << label;
    EXPECT_LE(r.relative_residual, kTol) << label;
    EXPECT_NEAR(r.relative_residual, true_residual(A, X, B), 1e-10) << label;
    EXPECT_LT(rel_error(X, ref), 1e-6) << label;
    EXPECT_LE(r.iterations, s->name() == "mg-pcg" ? 40 : 200) << label;
    ASSERT_EQ(mg->residual_history().size(), 3u);
    EXPECT_EQ(static_cast<int>(mg->residual_history()[0].size()) <= r.iterations, true);
    EXPECT_GE(mg->level_sizes().size(), 3u) << label;
  }
}

TEST_P(Systems, ConstrainedLaplacianAgreesWithCholmod) {
  const Mesh& mesh = nm().mesh;
  const SpMat Q = SpMat(-cotan_laplacian(mesh));
  const std::vector<int> known = fixed_set(mesh, 1);
  const Eigen::VectorXd f = smooth_field(mesh);
  Eigen::MatrixXd Y(known.size(), 2);
  for (std::size_t k = 0; k < known.size(); ++k) Y.row(k) << f[known[k]], 1.0;
  const Eigen::MatrixXd Bq = -rhs3(mesh).leftCols(2);  // linear term: a source
  FixedQuadratic ref;
  ref.precompute(Q, known, "cholmod");
  const Eigen::MatrixXd Xref = ref.solve(Y, Bq);
  register_geometric_multigrid("mg-geo-test", hierarchy_of(GetParam()), complement(Q.rows(), known),
                               {.pcg = true});
  for (const std::string backend : {"multigrid", "mg-pcg", "mg-geo-test"}) {
    FixedQuadratic fq;
    fq.precompute(Q, known, backend, tight());
    const Eigen::MatrixXd X = fq.solve(Y, Bq);
    const solvers::SolveReport& r = fq.last_report();
    print("constrained Laplacian", nm().name, backend, r, rel_error(X, Xref));
    EXPECT_TRUE(r.converged) << backend;
    EXPECT_LE(r.relative_residual, kTol) << backend;
    EXPECT_LT(rel_error(X, Xref), 1e-6) << backend;
    for (std::size_t k = 0; k < known.size(); ++k) {
      EXPECT_EQ(X(known[k], 0), Y(k, 0)) << "Dirichlet values kept exactly";
    }
  }
  solvers::unregister_linear_solver("mg-geo-test");
}

TEST_P(Systems, ConstrainedBiLaplacianAgreesWithCholmod) {
  const Mesh& mesh = nm().mesh;
  const SpMat Q = bilaplacian(mesh);
  const std::vector<int> known = fixed_set(mesh, 2);
  const Eigen::VectorXd f = smooth_field(mesh);
  Eigen::MatrixXd Y(known.size(), 1);
  for (std::size_t k = 0; k < known.size(); ++k) Y(k, 0) = f[known[k]];
  FixedQuadratic ref;
  ref.precompute(Q, known, "cholmod");
  const Eigen::MatrixXd Xref = ref.solve(Y);
  register_geometric_multigrid("mg-geo-test", hierarchy_of(GetParam()), complement(Q.rows(), known),
                               {.pcg = true});
  // The split preconditioner: K = −L_ff and M_f of the same free set.
  const std::vector<int> free = complement(Q.rows(), known);
  const SpMat K = submatrix(SpMat(-cotan_laplacian(mesh)), free, free);
  const Eigen::VectorXd mass = mass_diagonal(mesh)(free);
  const solvers::MultigridHierarchy restricted =
      solvers::restrict_hierarchy(hierarchy_of(GetParam()).prolongation, free);
  // With the boundary correction: L_fk and the fixed vertices' masses.
  const SpMat Lfk = submatrix(cotan_laplacian(mesh), free, known);
  const Eigen::VectorXd mass_fixed = mass_diagonal(mesh)(known);
  solvers::register_linear_solver("mg-split-geo", [&](const LinearSolverOptions& o) {
    auto s = std::make_unique<solvers::SplitBiLaplacianSolver>(o, K, mass, restricted);
    s->set_boundary(Lfk, mass_fixed);
    return s;
  });
  solvers::register_linear_solver("mg-split-amg", [&](const LinearSolverOptions& o) {
    auto s = std::make_unique<solvers::SplitBiLaplacianSolver>(o, K, mass);
    s->set_boundary(Lfk, mass_fixed);
    return s;
  });
  // Multigrid on Q_ff itself with the constant as the only near-null vector
  // converges slowly (hundreds of iterations; on camelhead the algebraic one
  // misses 1e-8 within 1000): run it only on the generated meshes, geometric
  // hierarchy. With [1 x y z] see the NearNullSpace tests; the split solver
  // is the method that also converges on camelhead.
  std::vector<std::string> backends = {"mg-split-geo", "mg-split-amg"};
  if (nm().name != "camelhead") backends.push_back("mg-geo-test");
  for (const std::string& backend : backends) {
    const bool split = backend.rfind("mg-split", 0) == 0;
    LinearSolverOptions o = tight();
    o.max_iterations = split ? 0 : 1000;
    FixedQuadratic fq;
    fq.precompute(Q, known, backend, o);
    const Eigen::MatrixXd X = fq.solve(Y);
    const solvers::SolveReport& r = fq.last_report();
    print("constrained bi-Laplacian", nm().name, backend, r, rel_error(X, Xref));
    EXPECT_TRUE(r.converged) << backend;
    EXPECT_LE(r.relative_residual, kTol) << backend;
    EXPECT_LT(rel_error(X, Xref), 1e-4) << backend;
    if (split) {  // with the boundary correction: a few tens at most
      EXPECT_LE(r.iterations, 20) << backend << ": outer iterations";
    }
  }
  solvers::unregister_linear_solver("mg-geo-test");
  solvers::unregister_linear_solver("mg-split-geo");
  solvers::unregister_linear_solver("mg-split-amg");
}

// ---- scaling, reporting, determinism ------------------------------------------

/// Iterations to 1e-8 on the 2.5k- and 10k-vertex planes.
TEST(Multigrid, IterationsStayFlatFrom2500To10000Vertices) {
  std::vector<int> screened_amg, screened_geo, constrained_amg, split_geo, split_boundary,
      qff_near_null, qff_k_cycle;
  for (int nx : {50, 100}) {
    const Mesh mesh = synth::plane({.nx = nx, .ny = nx});
    const MeshHierarchy h = build_hierarchy(mesh);
    const SpMat A = screened(mesh, 100.0);
    const Eigen::MatrixXd B = rhs3(mesh).leftCols(1);
    auto amg = solvers::make_linear_solver("mg-pcg", tight());
    amg->compute(A);
    amg->solve(B);
    ASSERT_TRUE(amg->last_report().converged);
    screened_amg.push_back(amg->last_report().iterations);
    auto geo = make_geometric_multigrid(h, {}, tight(), {.pcg = true});
    geo->compute(A);
    geo->solve(B);
    ASSERT_TRUE(geo->last_report().converged);
    screened_geo.push_back(geo->last_report().iterations);

    const std::vector<int> known = fixed_set(mesh, 2);
    const std::vector<int> free = complement(A.rows(), known);
    const SpMat K = submatrix(SpMat(-cotan_laplacian(mesh)), free, free);
    const Eigen::MatrixXd Bf = B(free, Eigen::all);
    auto lap = solvers::make_linear_solver("mg-pcg", tight());
    lap->compute(K);
    lap->solve(Bf);
    ASSERT_TRUE(lap->last_report().converged);
    constrained_amg.push_back(lap->last_report().iterations);

    const SpMat Q = submatrix(bilaplacian(mesh), free, free);
    solvers::SplitBiLaplacianSolver split(tight(), K, mass_diagonal(mesh)(free),
                                          solvers::restrict_hierarchy(h.prolongation, free));
    split.compute(Q);
    split.solve(Bf);
    ASSERT_TRUE(split.last_report().converged);
    split_geo.push_back(split.last_report().iterations);

    // The same with the boundary correction (L_fk and the fixed masses).
    solvers::SplitBiLaplacianSolver corrected(tight(), K, mass_diagonal(mesh)(free),
                                              solvers::restrict_hierarchy(h.prolongation, free));
    corrected.set_boundary(submatrix(cotan_laplacian(mesh), free, known),
                           mass_diagonal(mesh)(known));
    corrected.compute(Q);
    const Eigen::MatrixXd Xc = corrected.solve(Bf);
    ASSERT_TRUE(corrected.last_report().converged);
    EXPECT_GT(corrected.boundary_columns(), 0);
    auto direct = solvers::make_linear_solver("cholmod");
    direct->compute(Q);
    EXPECT_LT(rel_error(Xc, direct->solve(Bf)), 1e-5);
    split_boundary.push_back(corrected.last_report().iterations);

    MultigridSolver qff(tight(), {.pcg = true});
    qff.set_near_null_space(solvers::polynomial_near_null(positions(mesh, free), 1));
    qff.compute(Q);
    qff.solve(Bf);
    ASSERT_TRUE(qff.last_report().converged);
    qff_near_null.push_back(qff.last_report().iterations);

    MultigridSolver qk(tight(), solvers::fourth_order_multigrid_options());
    qk.set_near_null_space(qff.near_null_space());
    qk.compute(Q);
    qk.solve(Bf);
    ASSERT_TRUE(qk.last_report().converged);
    qff_k_cycle.push_back(qk.last_report().iterations);
  }
  auto check = [](const char* what, const std::vector<int>& it) {
    std::printf("[mg] iterations 2.5k -> 10k  %-22s %d -> %d\n", what, it[0], it[1]);
    EXPECT_LE(it[1], 1.5 * it[0]) << what;
  };
  check("screened mg-pcg/amg", screened_amg);
  check("screened mg-pcg/geo", screened_geo);
  check("constrained Lap amg", constrained_amg);
  check("bi-Lap split/geo", split_geo);
  check("bi-Lap split/geo+boundary", split_boundary);
  EXPECT_LT(split_boundary[1], split_geo[1]) << "the boundary correction saves outer iterations";
  check("bi-Lap Q_ff [1 x y z]", qff_near_null);
  check("bi-Lap Q_ff K-cycle", qff_k_cycle);
}

/// The unit-square grid of nx × nx vertices, sheared (x += 1.5 y): every
/// triangle has an angle above 90°, so the cotangent Laplacian has positive
/// off-diagonal entries, the same pattern at every resolution.
Mesh sheared_plane(int nx) {
  Mesh mesh = synth::plane({.nx = nx, .ny = nx});
  for (const auto v : mesh.vertices()) {
    auto p = mesh.point(v);
    p[0] += 1.5 * p[1];
    mesh.set_point(v, p);
  }
  return mesh;
}

TEST(Multigrid, FilteredAggregationKeepsIterationsFlatOnObtuseTriangles) {
  // Positive off-diagonal entries (obtuse triangles' cotangent weights) in
  // the aggregates and the smoothed prolongation make the iteration count
  // grow with the mesh; the filtered matrix (AggregationOptions::filter,
  // the default) drops them there, and the count stays flat.
  std::vector<int> filtered, plain;
  for (int nx : {50, 100, 200}) {
    const Mesh mesh = sheared_plane(nx);
    const std::vector<int> free = complement(mesh.n_vertices(), fixed_set(mesh, 2));
    const SpMat K = submatrix(SpMat(-cotan_laplacian(mesh)), free, free);
    Eigen::Index positive = 0, off = 0;
    for (Eigen::Index j = 0; j < K.outerSize(); ++j)
      for (SpMat::InnerIterator it(K, j); it; ++it)
        if (it.row() != j) {
          ++off;
          if (it.value() > 0.0) ++positive;
        }
    ASSERT_GT(positive, off / 10) << "the shear should make obtuse triangles";
    const Eigen::MatrixXd B = rhs3(mesh)(free, Eigen::all);
    auto ref = solvers::make_linear_solver("cholmod");
    ref->compute(K);
    const Eigen::MatrixXd Xref = ref->solve(B);
    for (bool filter : {true, false}) {
      MultigridOptions mo{.pcg = true};
      mo.aggregation.filter = filter;
      MultigridSolver mg(tight(), mo);
      mg.compute(K);
      const Eigen::MatrixXd X = mg.solve(B);
      ASSERT_TRUE(mg.last_report().converged) << nx << " filter " << filter;
      EXPECT_LE(true_residual(K, X, B), kTol);
      EXPECT_LT(rel_error(X, Xref), 1e-6);
      (filter ? filtered : plain).push_back(mg.last_report().iterations);
    }
  }
  std::printf(
      "[mg] sheared plane 2.5k -> 10k -> 40k: filtered %d -> %d -> %d, plain %d -> %d -> %d\n",
      filtered[0], filtered[1], filtered[2], plain[0], plain[1], plain[2]);
  EXPECT_LE(filtered[2], 1.5 * filtered[0]);
  EXPECT_LT(filtered[2], plain[2]);
}

TEST(Multigrid, FilterFallsBackWhereTheFilteredDiagonalIsNotPositive) {
  // 300 copies of a 6-unknown SPD block: a centre (diagonal 1) strongly
  // coupled to one neighbour (−0.5, diagonal 1) and weakly to four stiff
  // ones (−0.4 each, diagonal 100: below 0.08·√(1·100)). Lumping the weak
  // couplings would leave the centre a diagonal of 1 − 1.6 < 0, so the
  // finest level must be aggregated unfiltered: the same prolongation as
  // with the filter off (coarser levels may filter), and the solve still
  // cholmod's.
  const int blocks = 300;
  std::vector<Triplet> t;
  for (int b = 0; b < blocks; ++b) {
    const int c = 6 * b;
    t.emplace_back(c, c, 1.0);
    t.emplace_back(c + 1, c + 1, 1.0);
    t.emplace_back(c, c + 1, -0.5);
    t.emplace_back(c + 1, c, -0.5);
    for (int j = 2; j < 6; ++j) {
      t.emplace_back(c + j, c + j, 100.0);
      t.emplace_back(c, c + j, -0.4);
      t.emplace_back(c + j, c, -0.4);
    }
  }
  SpMat A(6 * blocks, 6 * blocks);
  A.setFromTriplets(t.begin(), t.end());
  solvers::AggregationOptions on, off;
  off.filter = false;
  const solvers::MultigridHierarchy hon = solvers::aggregation_hierarchy(A, on);
  const solvers::MultigridHierarchy hoff = solvers::aggregation_hierarchy(A, off);
  ASSERT_GE(hoff.levels(), 2) << "the strong pairs should aggregate";
  ASSERT_GE(hon.levels(), 2);
  const SpMat& Pon = hon.prolongations.front();
  const SpMat& Poff = hoff.prolongations.front();
  ASSERT_EQ(Pon.cols(), Poff.cols());
  EXPECT_EQ(SpMat(Pon - Poff).norm(), 0.0);
  const Eigen::MatrixXd B = Eigen::MatrixXd::Ones(A.rows(), 1);
  auto ref = solvers::make_linear_solver("cholmod");
  ref->compute(A);
  auto mg = solvers::make_linear_solver("mg-pcg", tight());
  mg->compute(A);
  const Eigen::MatrixXd X = mg->solve(B);
  EXPECT_TRUE(mg->last_report().converged);
  EXPECT_LT(rel_error(X, ref->solve(B)), 1e-6);
}

TEST(Multigrid, NonConvergenceIsReportedNotThrown) {
  const Mesh& mesh = meshes()[0].mesh;
  const SpMat A = screened(mesh, 100.0);
  const Eigen::MatrixXd B = rhs3(mesh);
  LinearSolverOptions one = tight();
  one.max_iterations = 1;
  for (const std::string name : {"multigrid", "mg-pcg"}) {
    auto s = solvers::make_linear_solver(name, one);
    s->compute(A);
    Eigen::MatrixXd X;
    ASSERT_NO_THROW(X = s->solve(B)) << name;
    const solvers::SolveReport& r = s->last_report();
    EXPECT_FALSE(r.converged) << name;
    EXPECT_EQ(r.iterations, 1) << name;
    EXPECT_GT(r.relative_residual, kTol) << name;
    EXPECT_NEAR(r.relative_residual, true_residual(A, X, B), 1e-12) << name;
    const auto& hist = dynamic_cast<const MultigridSolver&>(*s).residual_history();
    ASSERT_EQ(hist.size(), 3u);
    EXPECT_EQ(hist[0].size(), 1u);
  }
  const std::vector<int> known = fixed_set(mesh, 2);
  const std::vector<int> free = complement(A.rows(), known);
  solvers::SplitBiLaplacianSolver split(one, submatrix(SpMat(-cotan_laplacian(mesh)), free, free),
                                        mass_diagonal(mesh)(free));
  split.compute(submatrix(bilaplacian(mesh), free, free));
  split.solve(B(free, Eigen::all));
  EXPECT_FALSE(split.last_report().converged);
  EXPECT_EQ(split.last_report().iterations, 1);
}

TEST(Multigrid, ParallelSmootherIsDeterministic) {
  const Mesh& mesh = meshes()[1].mesh;
  const SpMat A = screened(mesh, 100.0);
  const Eigen::MatrixXd B = rhs3(mesh);
  const MeshHierarchy& h = hierarchy_of(1);
  for (bool pcg : {false, true}) {
    for (int variant : {0, 1, 2}) {  // algebraic, geometric, algebraic K-cycle
      const bool geometric = variant == 1;
      Eigen::MatrixXd X[2];
      int it[2] = {0, 0};
      for (int threads : {1, 2}) {
        MultigridOptions mo{.pcg = pcg, .threads = threads, .parallel_min_rows = 0};
        if (variant == 2) mo.cycle = solvers::MultigridCycle::K;
        std::unique_ptr<MultigridSolver> s =
            geometric ? std::make_unique<MultigridSolver>(tight(), mo, h.prolongation)
                      : std::make_unique<MultigridSolver>(tight(), mo);
        s->compute(A);
        X[threads - 1] = s->solve(B);
        it[threads - 1] = s->last_report().iterations;
      }
      EXPECT_EQ(it[0], it[1]);
      EXPECT_EQ((X[0] - X[1]).cwiseAbs().maxCoeff(), 0.0)
          << "pcg " << pcg << " variant " << variant << ": bit-identical";
    }
  }
  // The hierarchy does not depend on the projection's thread count either.
  const SpMat P1 = projection_prolongation(mesh, h.coarse[0], 8, 1);
  const SpMat P2 = projection_prolongation(mesh, h.coarse[0], 8, 2);
  EXPECT_EQ(SpMat(P1 - P2).norm(), 0.0);
}

TEST(Multigrid, BlockSolveEqualsColumnByColumnSolves) {
  // Columns are solved together (one pass over the matrices for all of
  // them) but each keeps its own iteration: the block result and the
  // per-column histories equal separate one-column solves, bit for bit.
  const Mesh& mesh = meshes()[1].mesh;
  const SpMat A = screened(mesh, 100.0);
  Eigen::MatrixXd B(A.rows(), 6);
  B.leftCols(3) = rhs3(mesh);
  B.col(3).setZero();  // a zero column is exact at x = 0
  B.col(4) = 2.0 * B.col(0) - B.col(2);
  B.col(5) = B.col(1).cwiseAbs();
  for (bool pcg : {false, true}) {
    MultigridSolver s(tight(), {.pcg = pcg});
    s.compute(A);
    const Eigen::MatrixXd X = s.solve(B);
    const auto block_history = s.residual_history();
    const int block_iterations = s.last_report().iterations;
    EXPECT_TRUE(s.last_report().converged);
    int most = 0;
    for (Eigen::Index c = 0; c < B.cols(); ++c) {
      const Eigen::MatrixXd x = s.solve(B.col(c));
      EXPECT_EQ((x.col(0) - X.col(c)).cwiseAbs().maxCoeff(), 0.0)
          << "pcg " << pcg << " column " << c;
      EXPECT_EQ(s.residual_history()[0], block_history[static_cast<std::size_t>(c)]) << c;
      most = std::max(most, s.last_report().iterations);
    }
    EXPECT_EQ(block_iterations, most);
    EXPECT_EQ(X.col(3).cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(Multigrid, RefactorReusesTheAnalysisAndKeepsNoSecondCopyOfA) {
  // The solver's finest level is its only copy of A (the frame frees its
  // lower triangle and recognises a repeated pattern by a fingerprint):
  // factor() with new values on the same pattern does not re-analyse, the
  // solution and the reported residual are those of the new matrix, and a
  // different pattern is analysed afresh.
  const Mesh& mesh = meshes()[1].mesh;
  const SpMat A1 = screened(mesh, 100.0), A2 = screened(mesh, 3.0);
  const Eigen::MatrixXd B = rhs3(mesh);
  MultigridSolver s(tight(), {.pcg = true});
  s.compute(A1);
  EXPECT_EQ(s.analysis_count(), 1);
  s.factor(A2);
  EXPECT_EQ(s.analysis_count(), 1) << "factor() with an unchanged pattern re-analysed";
  const Eigen::MatrixXd X2 = s.solve(B);
  auto ref = solvers::make_linear_solver("cholmod");
  ref->compute(A2);
  EXPECT_LT(rel_error(X2, ref->solve(B)), 1e-6);
  EXPECT_NEAR(s.last_report().relative_residual, true_residual(A2, X2, B), 1e-12);
  EXPECT_LE(s.last_report().relative_residual, kTol);
  SpMat D(A1.rows(), A1.cols());
  D.setIdentity();
  D *= 4.0;
  s.factor(D);
  EXPECT_EQ(s.analysis_count(), 2);
  EXPECT_LT(rel_error(s.solve(B), B / 4.0), 1e-12);

  // A failed factor() (the frame has already handed its lower triangle
  // over) leaves no solver, and the next factor() of the same pattern
  // recovers without a new analysis. Tridiagonal, diagonal 1, off-diagonal
  // 2: indefinite with a positive diagonal (its coarsest Cholesky fails);
  // then diagonal 5, SPD.
  const int m = 30;
  const SpMat bad = test::tridiagonal(m, 1.0, 2.0);
  MultigridSolver r(tight(), {.pcg = true});
  r.analyze(bad);
  EXPECT_THROW(r.factor(bad), solvers::SolverError);
  EXPECT_THROW(r.solve(Eigen::MatrixXd::Ones(m, 1)), solvers::SolverError);
  SpMat good = bad;
  for (int i = 0; i < m; ++i) good.coeffRef(i, i) = 5.0;
  r.factor(good);
  EXPECT_EQ(r.analysis_count(), 1);
  const Eigen::MatrixXd Bm = Eigen::MatrixXd::Ones(m, 1);
  const Eigen::MatrixXd Xm = r.solve(Bm);
  EXPECT_LE(true_residual(good, Xm, Bm), kTol);
}

TEST(Multigrid, RenumberingHandlesSeveralComponentsAndReturnsTheCallersOrder) {
  // Two meshes as one block-diagonal system, the second's unknowns
  // interleaved with the first's: the breadth-first renumbering must cover
  // both components and map the solution back to the caller's numbering.
  const SpMat A0 = screened(meshes()[0].mesh, 100.0);
  const SpMat A1 = screened(meshes()[1].mesh, 100.0);
  const Eigen::Index n0 = A0.rows(), n1 = A1.rows(), n = n0 + n1;
  std::vector<int> where(static_cast<std::size_t>(n));  // block index -> position
  std::iota(where.begin(), where.end(), 0);
  std::reverse(where.begin() + n0, where.end());  // scramble the second block
  std::vector<Eigen::Triplet<double>> t;
  for (int blk = 0; blk < 2; ++blk) {
    const SpMat& Ab = blk == 0 ? A0 : A1;
    const Eigen::Index off = blk == 0 ? 0 : n0;
    for (Eigen::Index j = 0; j < Ab.outerSize(); ++j)
      for (SpMat::InnerIterator it(Ab, j); it; ++it)
        t.emplace_back(where[static_cast<std::size_t>(off + it.row())],
                       where[static_cast<std::size_t>(off + it.col())], it.value());
  }
  SpMat A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) B.row(i) << std::sin(0.01 * i), std::cos(0.003 * i);
  auto ref = solvers::make_linear_solver("cholmod");
  ref->compute(A);
  const Eigen::MatrixXd Xref = ref->solve(B);
  // (Without the renumbering this system does not reach 1e-8 within 200
  // iterations: the aggregation of interleaved components is poor.)
  MultigridSolver s(tight(), {.pcg = true});
  s.compute(A);
  const Eigen::MatrixXd X = s.solve(B);
  EXPECT_TRUE(s.last_report().converged) << s.last_report().iterations << " iterations, residual "
                                         << s.last_report().relative_residual;
  EXPECT_LT((X - Xref).norm() / Xref.norm(), 1e-6);
  std::printf("[mg] two components, renumbered: %d iterations\n", s.last_report().iterations);
}

/// Block-diagonal system of `blocks`, the unknowns of every block after the
/// first in reverse order (interleaving nothing, but scrambling each small
/// block's numbering); where[k] is the position of block unknown k.
SpMat block_diagonal(const std::vector<SpMat>& blocks, std::vector<int>& where) {
  Eigen::Index n = 0;
  for (const SpMat& b : blocks) n += b.rows();
  where.resize(static_cast<std::size_t>(n));
  std::iota(where.begin(), where.end(), 0);
  std::vector<Eigen::Triplet<double>> t;
  Eigen::Index off = 0;
  for (std::size_t k = 0; k < blocks.size(); ++k) {
    const SpMat& b = blocks[k];
    if (k > 0) std::reverse(where.begin() + off, where.begin() + off + b.rows());
    for (Eigen::Index j = 0; j < b.outerSize(); ++j)
      for (SpMat::InnerIterator it(b, j); it; ++it)
        t.emplace_back(where[static_cast<std::size_t>(off + it.row())],
                       where[static_cast<std::size_t>(off + it.col())], it.value());
    off += b.rows();
  }
  SpMat A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

TEST(Multigrid, SmallComponentsAreFactoredDirectly) {
  // One 10k-vertex component and three of 81 (8 × 8 grids): with
  // direct_component_size 500 the small ones are factored by CHOLMOD, the
  // large one alone enters the hierarchy. The large component's solve is
  // then the one it gets by itself (same numbering, same right-hand side),
  // and the small ones are exact.
  const SpMat big = screened(meshes()[0].mesh, 100.0);
  const Mesh small_mesh = test::grid(8, 8);
  const SpMat small = screened(small_mesh, 3.0);
  std::vector<int> where;
  const SpMat A = block_diagonal({big, small, 2.0 * small, 0.5 * small}, where);
  const Eigen::Index n = A.rows(), nb = big.rows(), ns = n - nb;
  Eigen::MatrixXd B(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) B.row(i) << std::sin(0.01 * i), std::cos(0.003 * i);
  auto ref = solvers::make_linear_solver("cholmod");
  ref->compute(A);
  const Eigen::MatrixXd Xref = ref->solve(B);

  MultigridOptions mo{.pcg = true};
  mo.direct_component_size = 500;
  MultigridSolver s(tight(), mo);
  s.compute(A);
  EXPECT_EQ(s.direct_unknowns(), ns);
  ASSERT_FALSE(s.level_sizes().empty());
  EXPECT_EQ(s.level_sizes().front(), nb);
  const Eigen::MatrixXd X = s.solve(B);
  EXPECT_TRUE(s.last_report().converged);
  EXPECT_LE(s.last_report().relative_residual, kTol);
  EXPECT_NEAR(s.last_report().relative_residual, true_residual(A, X, B), 1e-12);
  EXPECT_LT(rel_error(X, Xref), 1e-6);
  // The small components' rows: a direct solve, exact to rounding.
  const std::vector<int> small_rows(where.begin() + nb, where.end());
  EXPECT_LT(rel_error(X(small_rows, Eigen::all), Xref(small_rows, Eigen::all)), 1e-12);
  // The large component's rows: what the large component gets alone.
  MultigridSolver alone(tight(), {.pcg = true});
  alone.compute(big);
  const Eigen::MatrixXd Xb = alone.solve(B.topRows(nb));
  const int split_iterations = s.last_report().iterations;
  EXPECT_EQ(split_iterations, alone.last_report().iterations);
  EXPECT_LT(rel_error(X.topRows(nb), Xb), 1e-13);

  // Same pattern, new values: the direct part is refactored with them.
  const SpMat A2 = 2.0 * A;
  s.factor(A2);
  EXPECT_EQ(s.analysis_count(), 1);
  ASSERT_NE(s.direct_solver(), nullptr);
  EXPECT_EQ(s.direct_solver()->analysis_count(), 1) << "the direct part re-analysed";
  const Eigen::MatrixXd X2 = s.solve(B);
  EXPECT_LT(rel_error(X2(small_rows, Eigen::all), 0.5 * Xref(small_rows, Eigen::all)), 1e-12);
  EXPECT_NEAR(s.last_report().relative_residual, true_residual(A2, X2, B), 1e-12);

  // A near-null space in the caller's numbering: its rows of the large
  // component go to the hierarchy.
  Eigen::MatrixXd N(n, 2);
  N.col(0).setOnes();
  for (Eigen::Index i = 0; i < n; ++i) N(i, 1) = static_cast<double>(i) / static_cast<double>(n);
  s.set_near_null_space(N);
  s.factor(A);
  const Eigen::MatrixXd Xn = s.solve(B);
  EXPECT_TRUE(s.last_report().converged);
  EXPECT_LT(rel_error(Xn, Xref), 1e-6);

  // Everything below the size: no hierarchy, one direct solve.
  mo.direct_component_size = static_cast<int>(n);
  MultigridSolver d(tight(), mo);
  d.compute(A);
  EXPECT_EQ(d.direct_unknowns(), n);
  EXPECT_TRUE(d.level_sizes().empty());
  const Eigen::MatrixXd Xd = d.solve(B);
  EXPECT_EQ(d.last_report().iterations, 1);
  EXPECT_TRUE(d.last_report().converged);
  EXPECT_LT(rel_error(Xd, Xref), 1e-12);
  EXPECT_NEAR(d.last_report().relative_residual, true_residual(A, Xd, B), 1e-14);
  std::printf("[mg] 10k + 3 × 81 unknowns, small ones direct: %d iterations (alone: %d)\n",
              split_iterations, alone.last_report().iterations);
}

TEST(Multigrid, DirectComponentErrors) {
  // An indefinite small component (positive diagonal, so the multigrid's
  // checks pass) beside an SPD large one: factor() names the direct part.
  MultigridOptions mo{.pcg = true};
  mo.direct_component_size = 100;
  std::vector<int> where;
  const SpMat A =
      block_diagonal({screened(test::grid(30, 30), 3.0), test::tridiagonal(40, 1.0, 2.0)}, where);
  MultigridSolver s(tight(), mo);
  try {
    s.compute(A);
    ADD_FAILURE() << "an indefinite component was factored";
  } catch (const solvers::SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("directly factored components (40 unknowns)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(s.solve(Eigen::MatrixXd::Ones(A.rows(), 1)), solvers::SolverError);
  mo.direct_component_size = -1;
  EXPECT_THROW(MultigridSolver(tight(), mo), solvers::SolverError);
}

TEST(Multigrid, FactoryAndRegistry) {
  const std::vector<std::string> names = solvers::linear_solver_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "multigrid"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "mg-pcg"), names.end());
  EXPECT_EQ(solvers::make_linear_solver("multigrid")->name(), "multigrid");
  EXPECT_EQ(solvers::make_linear_solver("mg-pcg")->name(), "mg-pcg");
  EXPECT_THROW(solvers::register_linear_solver("cholmod", [](const LinearSolverOptions& o) {
                 return solvers::make_linear_solver("ldlt", o);
               }),
               solvers::SolverError);
  EXPECT_THROW(solvers::make_linear_solver("mg-nothing"), solvers::SolverError);
  EXPECT_FALSE(solvers::unregister_linear_solver("mg-nothing"));
  // A geometric hierarchy of the wrong size is refused, naming the fix.
  MultigridSolver s(tight(), {}, hierarchy_of(1).prolongation);
  try {
    s.compute(screened(meshes()[0].mesh, 1.0));
    FAIL() << "no SolverError for a hierarchy of another size";
  } catch (const solvers::SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("restrict_hierarchy"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MultigridSolver(tight(), {.smoothing_steps = 0}), solvers::SolverError);
}

}  // namespace
}  // namespace blend
