// Properties of the discrete operators (libblend/core/laplacian.h).
#include "libblend/core/laplacian.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "libblend/core/geometry.h"
#include "libblend/core/topology.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

// Grid with interior vertices jittered in the plane: irregular, with obtuse
// triangles, still planar and valid.
Mesh jittered_grid(int n, double amount, unsigned seed) {
  Mesh m = test::grid(n, n);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amount, amount);
  auto X = points(m);
  for (auto v : m.vertices()) {
    if (m.is_boundary(v)) continue;
    X(v.idx(), 0) += u(rng) / n;
    X(v.idx(), 1) += u(rng) / n;
  }
  return m;
}

std::vector<Mesh> test_meshes() {
  std::vector<Mesh> ms;
  ms.push_back(test::tetrahedron());
  ms.push_back(test::icosphere(2));
  ms.push_back(jittered_grid(12, 0.35, 1));
  return ms;
}

}  // namespace

TEST(Laplacian, ConstantsAreInTheNullSpace) {
  for (const auto& m : test_meshes()) {
    const SparseMatrix L = cotan_laplacian(m);
    const Eigen::VectorXd one = Eigen::VectorXd::Ones(L.rows());
    EXPECT_LT((L * one).lpNorm<Eigen::Infinity>(), 1e-12 * L.coeffs().abs().maxCoeff());
  }
}

TEST(Laplacian, SymmetricAndNegativeSemiDefinite) {
  for (const auto& m : test_meshes()) {
    const SparseMatrix L = cotan_laplacian(m);
    const SparseMatrix Lt = L.transpose();
    EXPECT_LT((L - Lt).norm(), 1e-14 * L.norm());
    const Eigen::MatrixXd Ld(L);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Ld);
    const double scale = eig.eigenvalues().cwiseAbs().maxCoeff();
    EXPECT_LE(eig.eigenvalues().maxCoeff(), 1e-12 * scale);
    EXPECT_LT(eig.eigenvalues().minCoeff(), -1e-3 * scale);  // not the zero matrix
  }
}

TEST(Laplacian, ReproducesLinearFunctionsOnAPlanarMesh) {
  const Mesh m = jittered_grid(15, 0.4, 7);
  const SparseMatrix L = cotan_laplacian(m);
  const auto X = points(m);
  // The jitter must have produced obtuse triangles, or the test is weaker.
  int obtuse = 0;
  for (auto f : m.faces()) {
    std::vector<Eigen::Vector3d> p;
    for (auto v : m.fv_range(f)) p.push_back(X.row(v.idx()).transpose());
    for (int k = 0; k < 3; ++k)
      if ((p[(k + 1) % 3] - p[k]).dot(p[(k + 2) % 3] - p[k]) < 0) ++obtuse;
  }
  EXPECT_GT(obtuse, 10);
  const Eigen::VectorXd f = 2.0 * X.col(0) - 3.0 * X.col(1) + Eigen::VectorXd::Constant(X.rows(), 0.5);
  const Eigen::VectorXd Lf = L * f;
  int interior = 0;
  for (auto v : m.vertices()) {
    if (m.is_boundary(v)) continue;
    ++interior;
    EXPECT_NEAR(Lf[v.idx()], 0.0, 1e-12) << "vertex " << v.idx();
  }
  EXPECT_GT(interior, 100);
  // Boundary rows do not vanish (they carry the Neumann flux): the check
  // above is not trivially satisfied by a zero operator.
  EXPECT_GT(Lf.cwiseAbs().maxCoeff(), 1e-3);
}

TEST(MassMatrix, SumsToTheSurfaceArea) {
  for (const auto& m : test_meshes()) {
    const double area = surface_area(m);
    for (auto type : {MassType::Barycentric, MassType::Voronoi}) {
      const Eigen::VectorXd d = mass_diagonal(m, type);
      EXPECT_NEAR(d.sum(), area, 1e-12 * area);
      EXPECT_GT(d.minCoeff(), 0.0);
      const SparseMatrix M = mass_matrix(m, type);
      EXPECT_EQ(M.nonZeros(), M.rows());
      EXPECT_NEAR(Eigen::VectorXd(M.diagonal()).sum(), area, 1e-12 * area);
    }
  }
}

TEST(MassMatrix, VoronoiDiffersFromBarycentricOnIrregularMeshes) {
  const Mesh m = jittered_grid(10, 0.4, 3);
  const Eigen::VectorXd a = mass_diagonal(m, MassType::Barycentric);
  const Eigen::VectorXd b = mass_diagonal(m, MassType::Voronoi);
  EXPECT_GT((a - b).cwiseAbs().maxCoeff(), 1e-4 * a.maxCoeff());
}

// On the unit sphere −M⁻¹ L x ≈ 2 H n with H = 1 and n = x. Measured on an
// icosphere with 10242 vertices: the Voronoi mass gives a max relative error
// well under 1%; we assert 1% max and 0.2% mean (the stated tolerance).
TEST(Laplacian, MeanCurvatureNormalOnAFineSphere) {
  const Mesh m = test::icosphere(5);
  ASSERT_EQ(m.n_vertices(), 10242u);
  const SparseMatrix L = cotan_laplacian(m);
  const Eigen::VectorXd Minv = mass_diagonal(m, MassType::Voronoi).cwiseInverse();
  const auto X = points(m);
  const MatX3 Hn = -(Minv.asDiagonal() * (L * X));
  double max_err = 0.0, sum_err = 0.0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double err = (Hn.row(i) - 2.0 * X.row(i)).norm() / 2.0;
    max_err = std::max(max_err, err);
    sum_err += err;
  }
  RecordProperty("max_relative_error", std::to_string(max_err));
  EXPECT_LT(max_err, 1e-2);
  EXPECT_LT(sum_err / X.rows(), 2e-3);
  // The sign convention: the mean-curvature normal points outward.
  EXPECT_GT(Hn.row(0).dot(X.row(0)), 0.0);
}

TEST(Laplacian, DegenerateAndSliverTrianglesStayFinite) {
  // A fan around vertex 0 with one zero-area triangle (collinear 0,1,2)
  // and one sliver.
  MatX3 V(5, 3);
  V << 0, 0, 0,  //
      1, 0, 0,   //
      2, 0, 0,   // collinear with 0 and 1
      1, 1e-9, 0,  // sliver apex
      0, 1, 0;
  MatX3i F(3, 3);
  F << 0, 1, 4,  //
      1, 2, 3,   // nearly flat
      0, 2, 1;   // exactly zero area (collinear)
  const Mesh m = make_mesh(V, F);
  LaplacianOptions opt;
  const SparseMatrix L = cotan_laplacian(m, opt);
  for (int k = 0; k < L.outerSize(); ++k)
    for (SparseMatrix::InnerIterator it(L, k); it; ++it) {
      EXPECT_TRUE(std::isfinite(it.value()));
      if (it.row() != it.col()) {
        EXPECT_LE(std::abs(it.value()), opt.max_cot + 1e-9);
      }
    }
  const Eigen::VectorXd one = Eigen::VectorXd::Ones(5);
  EXPECT_LT((L * one).lpNorm<Eigen::Infinity>(), 1e-6);
}

TEST(Gradient, LinearFunctionHasConstantGradientAndDivGradIsL) {
  const Mesh m = jittered_grid(8, 0.3, 11);
  const SparseMatrix G = gradient(m);
  const auto X = points(m);
  const Eigen::VectorXd f = 2.0 * X.col(0) - 3.0 * X.col(1);
  const Eigen::VectorXd g = G * f;
  for (Eigen::Index face = 0; face < static_cast<Eigen::Index>(m.n_faces()); ++face) {
    EXPECT_NEAR(g[3 * face], 2.0, 1e-10);
    EXPECT_NEAR(g[3 * face + 1], -3.0, 1e-10);
    EXPECT_NEAR(g[3 * face + 2], 0.0, 1e-10);
  }
  const SparseMatrix DG = divergence(m) * G;
  const SparseMatrix L = cotan_laplacian(m);
  EXPECT_LT(Eigen::MatrixXd(DG - L).cwiseAbs().maxCoeff(), 1e-10);
}
