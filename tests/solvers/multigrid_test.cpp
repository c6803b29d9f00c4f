// Tests of the surface multigrid (issue 8): solvers/multigrid/multigrid.h
// (cycles, smoother, aggregation, restriction) and libblend/core/hierarchy.h
// (decimation + projection prolongation), on the three systems
//   screened Laplacian      A = M − tL
//   constrained Laplacian   −L with fixed vertices (ARAP global step)
//   constrained bi-Laplacian L M⁻¹ L with fixed vertices (thin-plate fill)
// against cholmod, on generated meshes and camelhead.off.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <numeric>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/hierarchy.h"
#include "libblend/core/laplacian.h"
#include "libblend/synth/synth.h"
#include "libblend/core/topology.h"
#include "solvers/linear/linear_solver.h"
#include "solvers/multigrid/multigrid.h"
#include "solvers/multigrid/split_bilaplacian.h"
#include "solvers/linear/quadratic.h"
#include "test_support.h"

namespace blend {
namespace {

using solvers::FixedQuadratic;
using solvers::LinearSolverOptions;
using solvers::MultigridOptions;
using solvers::MultigridSolver;
using solvers::SpMat;

constexpr double kTol = 1e-8;

LinearSolverOptions tight() {
  LinearSolverOptions o;
  o.tolerance = kTol;
  return o;
}

/// Smooth test function of position (n×1).
Eigen::VectorXd smooth_field(const Mesh& mesh) {
  const ConstPointsMap V = points(mesh);
  Eigen::VectorXd f(V.rows());
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    f[i] = std::sin(3.0 * V(i, 0)) + std::cos(2.0 * V(i, 1)) + V(i, 2) * V(i, 0);
  }
  return f;
}

/// n×3 right-hand side: M·(three smooth fields).
Eigen::MatrixXd rhs3(const Mesh& mesh) {
  const Eigen::VectorXd f = smooth_field(mesh);
  const ConstPointsMap V = points(mesh);
  Eigen::MatrixXd F(V.rows(), 3);
  F.col(0) = f;
  F.col(1) = V.col(1).array().square().matrix();
  F.col(2) = (4.0 * V.col(0)).array().cos().matrix();
  return mass_matrix(mesh) * F;
}

/// Screened Laplacian M − tL with t = t_scale · (mean edge length)².
SpMat screened(const Mesh& mesh, double t_scale) {
  const double h = mean_edge_length(mesh);
  return SpMat(mass_matrix(mesh) - t_scale * h * h * cotan_laplacian(mesh));
}

/// L M⁻¹ L (positive semi-definite).
SpMat bilaplacian(const Mesh& mesh) {
  const SpMat L = cotan_laplacian(mesh);
  const Eigen::VectorXd minv = mass_diagonal(mesh).cwiseInverse();
  return SpMat(L * minv.asDiagonal() * L);
}

/// Boundary vertices (closed meshes: a cap of vertices with z above
/// `cap_z`, and the lowest vertex, so every component is pinned).
std::vector<int> fixed_set(const Mesh& mesh, int rings, double cap_z = 0.7) {
  std::vector<int> seeds;
  for (const auto& loop : boundary_loops(mesh)) seeds.insert(seeds.end(), loop.begin(), loop.end());
  if (seeds.empty()) {
    const ConstPointsMap V = points(mesh);
    const double zmax = V.col(2).maxCoeff(), zmin = V.col(2).minCoeff();
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      if (V(i, 2) > zmin + cap_z * (zmax - zmin)) seeds.push_back(static_cast<int>(i));
    }
  }
  std::sort(seeds.begin(), seeds.end());
  seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
  if (rings <= 1) return seeds;
  std::vector<int> ring = k_ring(mesh, seeds, rings - 1);
  std::sort(ring.begin(), ring.end());
  return ring;
}

std::vector<int> complement(Eigen::Index n, const std::vector<int>& known) {
  std::vector<char> is(static_cast<std::size_t>(n), 0);
  for (int k : known) is[static_cast<std::size_t>(k)] = 1;
  std::vector<int> free;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!is[static_cast<std::size_t>(i)]) free.push_back(static_cast<int>(i));
  }
  return free;
}

double rel_error(const Eigen::MatrixXd& X, const Eigen::MatrixXd& ref) {
  return (X - ref).norm() / ref.norm();
}

double true_residual(const SpMat& A, const Eigen::MatrixXd& X, const Eigen::MatrixXd& B) {
  const Eigen::MatrixXd R = Eigen::MatrixXd(A * X) - B;
  double m = 0.0;
  for (Eigen::Index j = 0; j < B.cols(); ++j) m = std::max(m, R.col(j).norm() / B.col(j).norm());
  return m;
}

/// Positions of the vertices `rows` (|rows| × 3).
Eigen::MatrixXd positions(const Mesh& mesh, const std::vector<int>& rows) {
  return points(mesh)(rows, Eigen::all);
}

/// A(rows, cols) as a sparse submatrix.
SpMat submatrix(const SpMat& A, const std::vector<int>& rows, const std::vector<int>& cols) {
  std::vector<int> cmap(static_cast<std::size_t>(A.cols()), -1), rmap(static_cast<std::size_t>(A.rows()), -1);
  for (std::size_t k = 0; k < cols.size(); ++k) cmap[static_cast<std::size_t>(cols[k])] = static_cast<int>(k);
  for (std::size_t k = 0; k < rows.size(); ++k) rmap[static_cast<std::size_t>(rows[k])] = static_cast<int>(k);
  std::vector<Triplet> t;
  for (Eigen::Index j = 0; j < A.outerSize(); ++j) {
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      const int r = rmap[static_cast<std::size_t>(it.row())], c = cmap[static_cast<std::size_t>(j)];
      if (r >= 0 && c >= 0) t.emplace_back(r, c, it.value());
    }
  }
  SpMat S(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cols.size()));
  S.setFromTriplets(t.begin(), t.end());
  return S;
}

struct NamedMesh {
  std::string name;
  Mesh mesh;
};

/// ~10k-vertex generated meshes and camelhead.off (when present).
const std::vector<NamedMesh>& meshes() {
  static const std::vector<NamedMesh> m = [] {
    std::vector<NamedMesh> v;
    v.push_back({"plane100", synth::plane({.nx = 100, .ny = 100})});
    v.push_back({"sphere5", synth::sphere({.subdivisions = 5})});
    synth::BumpOptions bo;
    bo.patch.resolution = 100;
    bo.patch.support = synth::SupportKind::cylinder;
    v.push_back({"bump_cylinder100", synth::bump_patch(bo).mesh});
    if (const auto path = test::data_file("camelhead.off")) {
      v.push_back({"camelhead", io::read_mesh(*path)});
    }
    return v;
  }();
  return m;
}

const MeshHierarchy& hierarchy_of(std::size_t i) {
  static std::vector<std::unique_ptr<MeshHierarchy>> cache(8);
  if (!cache[i]) cache[i] = std::make_unique<MeshHierarchy>(build_hierarchy(meshes()[i].mesh));
  return *cache[i];
}

void print(const std::string& what, const std::string& mesh, const std::string& backend,
           const solvers::SolveReport& r, double err) {
  std::printf("[mg] %-22s %-18s %-10s it=%3d res=%.2e err=%.2e\n", what.c_str(), mesh.c_str(),
              backend.c_str(), r.iterations, r.relative_residual, err);
}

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
  // converges slowly (150–1000 iterations; on camelhead the algebraic one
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
    if (split) {  // with the boundary correction: 10–14 on these meshes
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
    corrected.set_boundary(submatrix(cotan_laplacian(mesh), free, known), mass_diagonal(mesh)(known));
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
  std::printf("[mg] sheared plane 2.5k -> 10k -> 40k: filtered %d -> %d -> %d, plain %d -> %d -> %d\n",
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
    std::printf("[mg] split, replacement every %d: after 6 iterations recurrence %.17e, true %.17e\n",
                period, last, truth);
    // Without replacement the recurrence is 5e-14 (relative) off here.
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
  std::printf("[mg] split on plane100: %d outer iterations, %d with the boundary correction\n", plain,
              s.last_report().iterations);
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
      EXPECT_EQ((x.col(0) - X.col(c)).cwiseAbs().maxCoeff(), 0.0) << "pcg " << pcg << " column " << c;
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
  // iterations — 3.4e-2 — a finding recorded in docs/multigrid.md.)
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
  const SpMat A = block_diagonal({screened(test::grid(30, 30), 3.0), test::tridiagonal(40, 1.0, 2.0)},
                                 where);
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
  // the iterations are needed (about 120, with the filtered aggregation);
  // with [1 x y z] it converges in tens.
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
    std::printf("[mg] bi-Laplacian on Q_ff, %s: constant %d iterations, [1 x y z] %d (error %.1e)\n",
                meshes()[static_cast<std::size_t>(which)].name.c_str(),
                constant.last_report().iterations, r.iterations, rel_error(X, Xref));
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
                100.0 * static_cast<double>(fourth.memory_bytes()) / static_cast<double>(linear.memory_bytes()));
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
  EXPECT_THROW(solvers::aggregation_hierarchy(A, Eigen::MatrixXd::Ones(3, 1)), solvers::SolverError);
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

TEST(Multigrid, FactoryAndRegistry) {
  const std::vector<std::string> names = solvers::available_linear_solver_names();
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
