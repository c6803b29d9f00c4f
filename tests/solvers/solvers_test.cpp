// Tests of the solver layer: every LinearSolver backend (value-parameterized
// over every registered backend, linear_solver_names()) and FixedQuadratic on top of each.
#include <gtest/gtest.h>

#include <cctype>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "solvers/linear/cg_solver.h"
#include "solvers/linear/cholmod_solver.h"
#include "solvers/linear/linear_solver.h"
#include "solvers/linear/quadratic.h"
#include "solvers/linear/spd_solver_base.h"
#include "test_support.h"

namespace blend::solvers {
namespace {

using Trip = Eigen::Triplet<double>;

/// 5-point grid Laplacian (positive semi-definite, nx·ny unknowns) scaled by
/// `scale`, plus `shift`·I: SPD for shift > 0. Full storage.
SpMat grid_laplacian(int nx, int ny, double scale, double shift) {
  std::vector<Trip> t;
  auto id = [nx](int x, int y) { return y * nx + x; };
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      const int i = id(x, y);
      t.emplace_back(i, i, shift);
      auto edge = [&](int j) {
        t.emplace_back(i, i, scale);
        t.emplace_back(i, j, -scale);
      };
      if (x > 0) edge(id(x - 1, y));
      if (x + 1 < nx) edge(id(x + 1, y));
      if (y > 0) edge(id(x, y - 1));
      if (y + 1 < ny) edge(id(x, y + 1));
    }
  }
  SpMat A(nx * ny, nx * ny);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

/// Graph Laplacian L of the path 0-1-…-(n−1) with unit weights, in the sign
/// convention L_ii = −deg(i), L_ij = 1: negative semi-definite, so Q = −L.
SpMat path_laplacian(int n) {
  std::vector<Trip> t;
  for (int i = 0; i + 1 < n; ++i) {
    t.emplace_back(i, i + 1, 1.0);
    t.emplace_back(i + 1, i, 1.0);
    t.emplace_back(i, i, -1.0);
    t.emplace_back(i + 1, i + 1, -1.0);
  }
  SpMat L(n, n);
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

/// Deterministic, non-trivial n×k block.
Eigen::MatrixXd smooth_block(Eigen::Index n, Eigen::Index k, double phase = 0.0) {
  Eigen::MatrixXd X(n, k);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < k; ++j) {
      X(i, j) = std::sin(0.37 * static_cast<double>(i) + 1.3 * static_cast<double>(j) + phase) +
                0.1 * static_cast<double>(j);
    }
  }
  return X;
}

double rel_error(const Eigen::MatrixXd& X, const Eigen::MatrixXd& ref) {
  return (X - ref).norm() / ref.norm();
}

/// Max over columns of ‖A X − B‖ / ‖B‖, computed independently of the layer.
double true_residual(const SpMat& A, const Eigen::MatrixXd& X, const Eigen::MatrixXd& B) {
  const Eigen::MatrixXd R = Eigen::MatrixXd(A * X) - B;
  double m = 0.0;
  for (Eigen::Index j = 0; j < B.cols(); ++j) m = std::max(m, R.col(j).norm() / B.col(j).norm());
  return m;
}

bool is_direct(const std::string& name) { return linear_solver_info(name).direct; }

// gtest names allow letters, digits and '_' only ("cg-jacobi" → "cg_jacobi").
// Runs fn; true when it did not throw. An iterative backend may still find a
// matrix not positive definite (a multigrid factors its coarsest level); the
// error must then say so.
template <typename Fn>
bool maybe_not_spd(Fn&& fn) {
  try {
    fn();
    return true;
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("not positive definite"), std::string::npos) << e.what();
    return false;
  }
}

std::string backend_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string name = info.param;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
}

class Backend : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<LinearSolver> make(const LinearSolverOptions& options = {}) {
    return make_linear_solver(GetParam(), options);
  }
};

INSTANTIATE_TEST_SUITE_P(AllBackends, Backend, ::testing::ValuesIn(linear_solver_names()),
                         backend_name);

// ---- LinearSolver ----------------------------------------------------------

TEST_P(Backend, SolvesSeveralRightHandSidesAtOnce) {
  const SpMat A = grid_laplacian(20, 20, 1.0, 1.0);
  const Eigen::MatrixXd Xs = smooth_block(A.rows(), 3);
  const Eigen::MatrixXd B = A * Xs;
  auto s = make();
  EXPECT_EQ(s->name(), GetParam());
  s->compute(A);
  EXPECT_EQ(s->size(), A.rows());
  const Eigen::MatrixXd X = s->solve(B);
  ASSERT_EQ(X.rows(), A.rows());
  ASSERT_EQ(X.cols(), 3);
  EXPECT_LT(rel_error(X, Xs), 1e-8);
  // Each column on its own, too (no column mixing).
  for (int j = 0; j < 3; ++j) EXPECT_LT(rel_error(X.col(j), Xs.col(j)), 1e-8) << "column " << j;
  const SolveReport& r = s->last_report();
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.relative_residual, 1e-9);
  if (is_direct(GetParam())) {
    EXPECT_EQ(r.iterations, 1);
  } else {
    // A multigrid factors a system this small at its coarsest level: 1.
    EXPECT_GE(r.iterations, 1);
  }
}

TEST_P(Backend, ReportsTheActualResidual) {
  const SpMat A = grid_laplacian(15, 10, 1.0, 0.5);
  const Eigen::MatrixXd B = smooth_block(A.rows(), 2, 0.4);
  auto s = make();
  s->compute(A);
  const Eigen::MatrixXd X = s->solve(B);
  const double expected = true_residual(A, X, B);
  EXPECT_GT(expected, 0.0);  // a floating-point solve is never exact here
  // Same quantity; only the summation order differs (round-off level).
  EXPECT_GT(s->last_report().relative_residual, 0.0);
  EXPECT_NEAR(s->last_report().relative_residual, expected, 0.2 * expected);
}

TEST_P(Backend, ReadsOnlyTheLowerTriangle) {
  const SpMat A = grid_laplacian(12, 9, 1.0, 0.3);
  const SpMat lower = A.triangularView<Eigen::Lower>();
  const Eigen::MatrixXd Xs = smooth_block(A.rows(), 2);
  const Eigen::MatrixXd B = A * Xs;
  auto s = make();
  s->compute(lower);
  EXPECT_LT(rel_error(s->solve(B), Xs), 1e-8);
  // Garbage in the upper triangle is ignored.
  SpMat skewed = A;
  for (int c = 0; c < skewed.outerSize(); ++c) {
    for (SpMat::InnerIterator it(skewed, c); it; ++it) {
      if (it.row() < c) it.valueRef() = 1e3;
    }
  }
  s->compute(skewed);
  EXPECT_LT(rel_error(s->solve(B), Xs), 1e-8);
}

TEST_P(Backend, RefactorWithSamePatternReusesTheAnalysis) {
  const SpMat A1 = grid_laplacian(16, 16, 1.0, 1.0);
  const SpMat A2 = grid_laplacian(16, 16, 2.5, 0.2);  // same pattern, new values
  const Eigen::MatrixXd Xs = smooth_block(A1.rows(), 2);
  auto s = make();
  s->compute(A1);
  EXPECT_EQ(s->analysis_count(), 1);
  EXPECT_LT(rel_error(s->solve(A1 * Xs), Xs), 1e-8);

  s->factor(A2);
  EXPECT_EQ(s->analysis_count(), 1) << "factor() with an unchanged pattern re-analysed";
  const Eigen::MatrixXd B2 = A2 * Xs;
  EXPECT_LT(rel_error(s->solve(B2), Xs), 1e-8) << "solution of the old matrix";

  // A different pattern (diagonal only) is detected and analysed afresh.
  SpMat D(A1.rows(), A1.cols());
  D.setIdentity();
  D *= 4.0;
  s->factor(D);
  EXPECT_EQ(s->analysis_count(), 2);
  EXPECT_LT(rel_error(s->solve(B2), B2 / 4.0), 1e-12);
}

TEST_P(Backend, FactorWithoutAnalyzeAnalysesFirst) {
  const SpMat A = grid_laplacian(6, 5, 1.0, 1.0);
  const Eigen::MatrixXd Xs = smooth_block(A.rows(), 1);
  auto s = make();
  s->factor(A);
  EXPECT_EQ(s->analysis_count(), 1);
  EXPECT_LT(rel_error(s->solve(A * Xs), Xs), 1e-8);
}

TEST_P(Backend, NegativeDefiniteThrows) {
  const SpMat A = -grid_laplacian(8, 8, 1.0, 1.0);
  auto s = make();
  s->analyze(A);
  try {
    s->factor(A);
    FAIL() << "no SolverError for a negative definite matrix";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("not positive definite"), std::string::npos) << e.what();
  }
  EXPECT_THROW(s->solve(Eigen::MatrixXd::Ones(A.rows(), 1)), SolverError);
}

TEST_P(Backend, IndefiniteWithPositiveDiagonalThrowsForDirectBackends) {
  // Tridiagonal, diagonal 1, off-diagonal 2: eigenvalues 1 + 4cos(kπ/(n+1)),
  // so indefinite although every diagonal entry is positive.
  const int n = 30;
  const SpMat A = test::tridiagonal(n, 1.0, 2.0);
  auto s = make();
  s->analyze(A);
  if (!is_direct(GetParam())) {
    // Documented: cg checks only the diagonal; indefiniteness is not an
    // error. A multigrid may detect it at its coarsest (direct) level.
    if (maybe_not_spd([&] { s->factor(A); })) EXPECT_NO_THROW(s->solve(Eigen::MatrixXd::Ones(n, 1)));
    return;
  }
  try {
    s->factor(A);
    FAIL() << "no SolverError for an indefinite matrix";
  } catch (const SolverError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("not positive definite"), std::string::npos) << what;
    EXPECT_NE(what.find(GetParam()), std::string::npos) << what;
  }
  EXPECT_THROW(s->solve(Eigen::MatrixXd::Ones(n, 1)), SolverError);

  // The solver recovers: same pattern, SPD values (diagonal 5 > 2·2).
  SpMat good = A;
  for (int c = 0; c < n; ++c) good.coeffRef(c, c) = 5.0;
  s->factor(good);
  EXPECT_EQ(s->analysis_count(), 1);
  const Eigen::MatrixXd Xs = smooth_block(n, 2);
  EXPECT_LT(rel_error(s->solve(good * Xs), Xs), 1e-10);
}

TEST_P(Backend, RejectsInvalidInput) {
  const SpMat A = grid_laplacian(5, 4, 1.0, 1.0);
  auto s = make();
  EXPECT_THROW(s->solve(Eigen::MatrixXd::Ones(A.rows(), 1)), SolverError) << "before factor";
  EXPECT_THROW(s->analyze(SpMat(4, 5)), SolverError) << "not square";
  EXPECT_THROW(s->factor(SpMat(4, 5)), SolverError) << "not square";

  SpMat with_nan = A;
  with_nan.coeffRef(3, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(s->factor(with_nan), SolverError) << "NaN in A";
  SpMat with_inf = A;
  with_inf.coeffRef(7, 7) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(s->factor(with_inf), SolverError) << "Inf in A";

  s->compute(A);
  EXPECT_THROW(s->solve(Eigen::MatrixXd::Ones(A.rows() + 1, 2)), SolverError) << "too many rows";
  EXPECT_THROW(s->solve(Eigen::MatrixXd::Ones(A.rows() - 1, 2)), SolverError) << "too few rows";
  Eigen::MatrixXd B = Eigen::MatrixXd::Ones(A.rows(), 2);
  B(4, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(s->solve(B), SolverError) << "NaN in B";
  // Still usable after the rejected calls.
  EXPECT_LT(true_residual(A, s->solve(Eigen::MatrixXd::Ones(A.rows(), 2)),
                          Eigen::MatrixXd::Ones(A.rows(), 2)),
            1e-9);
}

TEST_P(Backend, MissingDiagonalThrows) {
  SpMat A = grid_laplacian(4, 4, 1.0, 1.0);
  A.coeffRef(5, 5) = 0.0;
  A.prune(0.0);  // structurally absent diagonal
  auto s = make();
  try {
    s->compute(A);
    FAIL() << "no SolverError for a missing diagonal entry";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("A(5,5)"), std::string::npos) << e.what();
  }
}

TEST_P(Backend, EmptySystem) {
  auto s = make();
  s->compute(SpMat(0, 0));
  EXPECT_EQ(s->size(), 0);
  const Eigen::MatrixXd X = s->solve(Eigen::MatrixXd(0, 3));
  EXPECT_EQ(X.rows(), 0);
  EXPECT_EQ(X.cols(), 3);
  EXPECT_TRUE(s->last_report().converged);
  EXPECT_THROW(s->solve(Eigen::MatrixXd::Ones(1, 1)), SolverError);
}

TEST_P(Backend, ZeroColumnGivesZeroSolution) {
  const SpMat A = grid_laplacian(6, 6, 1.0, 1.0);
  auto s = make();
  s->compute(A);
  Eigen::MatrixXd B = smooth_block(A.rows(), 2);
  B.col(0).setZero();
  const Eigen::MatrixXd X = s->solve(B);
  EXPECT_EQ(X.col(0).norm(), 0.0);
  EXPECT_LT(true_residual(A, X.col(1), B.col(1)), 1e-9);
}

TEST_P(Backend, InvalidOptionsThrow) {
  LinearSolverOptions bad_tol;
  bad_tol.tolerance = 0.0;
  EXPECT_THROW(make(bad_tol), SolverError);
  LinearSolverOptions bad_iter;
  bad_iter.max_iterations = -1;
  EXPECT_THROW(make(bad_iter), SolverError);
  LinearSolverOptions bad_steps;
  bad_steps.max_refinement_steps = -2;
  EXPECT_THROW(make(bad_steps), SolverError);
  LinearSolverOptions bad_threads;
  bad_threads.num_threads = -1;
  EXPECT_THROW(make(bad_threads), SolverError);
}

TEST_P(Backend, IterativeRefinementOnlyWhenNeededAndNeverHurts) {
  if (!is_direct(GetParam())) {
    LinearSolverOptions always;
    always.refinement_threshold = 0.0;
    auto s = make(always);
    s->compute(grid_laplacian(10, 10, 1.0, 1.0));
    s->solve(smooth_block(100, 1));
    EXPECT_EQ(s->last_report().refinement_steps, 0) << "cg does not refine";
    return;
  }
  // Ill-conditioned: grid bi-Laplacian with a tiny shift.
  const SpMat L = grid_laplacian(30, 30, 1.0, 0.0);
  SpMat A = L * L;
  for (int i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += 1e-9;
  const Eigen::MatrixXd B = smooth_block(A.rows(), 2);

  LinearSolverOptions none;
  none.max_refinement_steps = 0;
  auto plain = make(none);
  plain->compute(A);
  plain->solve(B);
  EXPECT_EQ(plain->last_report().refinement_steps, 0);

  LinearSolverOptions always;
  always.refinement_threshold = 0.0;  // every column qualifies
  auto refined = make(always);
  refined->compute(A);
  const Eigen::MatrixXd X = refined->solve(B);
  EXPECT_GE(refined->last_report().refinement_steps, 1);
  EXPECT_LE(refined->last_report().refinement_steps, 2);
  EXPECT_LE(refined->last_report().relative_residual, plain->last_report().relative_residual);
  // The residual of this ill-conditioned system is itself only accurate to
  // a few digits (cancellation in A·X), hence the loose comparison.
  EXPECT_NEAR(refined->last_report().relative_residual, true_residual(A, X, B),
              0.3 * true_residual(A, X, B));

  // A well-conditioned system is not refined with the default threshold.
  auto s = make();
  s->compute(grid_laplacian(10, 10, 1.0, 1.0));
  s->solve(smooth_block(100, 1));
  EXPECT_EQ(s->last_report().refinement_steps, 0);
}

/// A diagonal backend that says it keeps its own matrix (SpdSolverBase then
/// frees its lower triangle) but, unlike the multigrid, forgets to compute
/// residuals: the frame's guard must say so instead of using the freed copy.
class DiagonalKeepsMatrix final : public SpdSolverBase {
 public:
  explicit DiagonalKeepsMatrix(bool implements_residual)
      : SpdSolverBase({}), implements_residual_(implements_residual) {}
  std::string name() const override { return "diagonal-keeps-matrix"; }

 private:
  void analyze_lower(const SpMat&) override {}
  void factor_lower(const SpMat& lower) override { d_ = lower.diagonal(); }
  Eigen::MatrixXd solve_factored(const Eigen::MatrixXd& B) override {
    report_.converged = true;
    report_.iterations = 1;
    return d_.cwiseInverse().asDiagonal() * B;
  }
  bool is_direct() const override { return false; }
  bool keeps_matrix() const override { return true; }
  Eigen::MatrixXd own_residual(const Eigen::MatrixXd& B, const Eigen::MatrixXd& X) const override {
    if (!implements_residual_) return SpdSolverBase::own_residual(B, X);
    return B - d_.asDiagonal() * X;
  }
  bool implements_residual_;
  Eigen::VectorXd d_;
};

TEST(CholmodSolver, ManySolvesGivesTheSameSolutionsAndRefactors) {
  const SpMat A1 = grid_laplacian(40, 30, 1.0, 0.5);
  const SpMat A2 = grid_laplacian(40, 30, 2.5, 0.2);  // same pattern, new values
  LinearSolverOptions many;
  many.many_solves = true;
  auto plain = make_linear_solver("cholmod");
  auto fast = make_linear_solver("cholmod", many);
  plain->compute(A1);
  fast->compute(A1);
  for (int k = 1; k <= 5; ++k) {
    const Eigen::MatrixXd B = A1 * smooth_block(A1.rows(), k, 0.3 * k);
    EXPECT_LT(rel_error(fast->solve(B), plain->solve(B)), 1e-12) << k << " columns";
  }
  // A new factorization of the simplicial factor: analysed again, right answer.
  const Eigen::MatrixXd X = smooth_block(A2.rows(), 3);
  fast->factor(A2);
  EXPECT_LT(rel_error(fast->solve(A2 * X), X), 1e-10);
  fast->factor(A1);
  EXPECT_LT(rel_error(fast->solve(A1 * X), X), 1e-10);
  SpMat N = -A1;
  EXPECT_THROW(fast->factor(N), SolverError);
}

/// Block-diagonal matrix of grid Laplacians (sides `sides`, scaled by
/// `scales`, shifted by 0.3 or `shift` for block `shifted`), its unknowns
/// shuffled so that the blocks interleave.
SpMat shuffled_blocks(const std::vector<int>& sides, const std::vector<double>& scales,
                      std::size_t shifted = SIZE_MAX, double shift = 0.3) {
  std::vector<Trip> t;
  int offset = 0;
  for (std::size_t b = 0; b < sides.size(); ++b) {
    const SpMat G = grid_laplacian(sides[b], sides[b], scales[b], b == shifted ? shift : 0.3);
    for (int j = 0; j < G.outerSize(); ++j)
      for (SpMat::InnerIterator it(G, j); it; ++it)
        t.emplace_back(offset + static_cast<int>(it.row()), offset + j, it.value());
    offset += static_cast<int>(G.rows());
  }
  const int n = offset;
  // i → (i·7919 + 13) mod n is a permutation: n is not a multiple of the
  // prime 7919, so the two are coprime.
  for (auto& e : t)
    e = Trip((e.row() * 7919 + 13) % n, (e.col() * 7919 + 13) % n, e.value());
  SpMat A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

TEST(CholmodSolver, IndependentBlocksAreFactoredApartForAnyThreadCount) {
  // Two components of at least 4096 unknowns get a factor each; the two
  // small ones share a third.
  const std::vector<int> sides = {70, 66, 30, 10};
  const SpMat A = shuffled_blocks(sides, {1.0, 2.0, 0.5, 3.0});
  const Eigen::MatrixXd X = smooth_block(A.rows(), 3);
  const Eigen::MatrixXd B = A * X;
  std::vector<Eigen::MatrixXd> solutions;
  for (int threads : {1, 2, 3}) {
    LinearSolverOptions o;
    o.num_threads = threads;
    CholmodSolver s(o);
    s.compute(A);
    EXPECT_EQ(s.block_count(), 3);
    solutions.push_back(s.solve(B));
    EXPECT_LT(true_residual(A, solutions.back(), B), 1e-12);
  }
  EXPECT_LT(rel_error(solutions[0], X), 1e-10);
  EXPECT_TRUE(solutions[1] == solutions[0]) << "2 threads differ from 1";
  EXPECT_TRUE(solutions[2] == solutions[0]) << "3 threads differ from 1";
  // The whole system factored by another backend agrees.
  auto ldlt = make_linear_solver("ldlt");
  ldlt->compute(A);
  EXPECT_LT(rel_error(solutions[0], ldlt->solve(B)), 1e-12);

  // New values, same pattern: the blocks' analyses are kept; many solves
  // (simplicial factors) give the same answer.
  const SpMat A2 = shuffled_blocks(sides, {2.0, 0.7, 1.5, 1.0});
  for (bool many : {false, true}) {
    LinearSolverOptions o;
    o.many_solves = many;
    CholmodSolver s(o);
    s.compute(A);
    const int analyses = s.analysis_count();
    s.factor(A2);
    if (!many) EXPECT_EQ(s.analysis_count(), analyses);
    EXPECT_LT(rel_error(s.solve(A2 * X), X), 1e-10) << "many_solves " << many;
  }

  // One block indefinite (a positive diagonal, a negative eigenvalue): the
  // error names it.
  const SpMat bad = shuffled_blocks(sides, {1.0, 1.0, 0.5, 3.0}, 1, -1.0);
  CholmodSolver s;
  try {
    s.compute(bad);
    ADD_FAILURE() << "factored a matrix with a negative definite block";
  } catch (const SolverError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("not positive definite"), std::string::npos) << what;
    EXPECT_NE(what.find("independent block 1 (4356 of"), std::string::npos) << what;
  }
  EXPECT_THROW(s.solve(B), SolverError);
  // The same pattern with good values factors again.
  s.factor(A);
  EXPECT_LT(rel_error(s.solve(B), X), 1e-10);

  // A connected system is one block.
  CholmodSolver one;
  one.compute(grid_laplacian(80, 80, 1.0, 0.1));
  EXPECT_EQ(one.block_count(), 1);
}

TEST(SpdSolverBase, BackendThatKeepsItsMatrixGivesTheResidual) {
  SpMat D(20, 20);
  std::vector<Trip> t;
  for (int i = 0; i < 20; ++i) t.emplace_back(i, i, 1.0 + i);
  D.setFromTriplets(t.begin(), t.end());
  const Eigen::MatrixXd B = smooth_block(20, 2);
  // The default factor_lower_owned forwards to factor_lower; the residual
  // comes from the backend (zero here: the diagonal solve is exact).
  DiagonalKeepsMatrix good(true);
  good.compute(D);
  EXPECT_LT(rel_error(good.solve(B), D.diagonal().cwiseInverse().asDiagonal() * B), 1e-15);
  EXPECT_LT(good.last_report().relative_residual, 1e-15);
  good.factor(SpMat(2.0 * D));  // same pattern: recognised by its fingerprint
  EXPECT_EQ(good.analysis_count(), 1);
  DiagonalKeepsMatrix bad(false);
  bad.compute(D);
  try {
    bad.solve(B);
    FAIL() << "no SolverError from a backend that keeps its matrix but gives no residual";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("does not compute residuals"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("diagonal-keeps-matrix"), std::string::npos) << e.what();
  }
}

TEST(CgSolver, IterationLimitIsReportedNotThrown) {
  const SpMat A = grid_laplacian(60, 60, 1.0, 1e-3);
  const Eigen::MatrixXd B = smooth_block(A.rows(), 2);
  LinearSolverOptions options;
  options.max_iterations = 2;
  auto s = make_linear_solver("cg", options);
  s->compute(A);
  Eigen::MatrixXd X;
  ASSERT_NO_THROW(X = s->solve(B));
  const SolveReport& r = s->last_report();
  EXPECT_FALSE(r.converged);
  EXPECT_LE(r.iterations, 2);
  EXPECT_GE(r.iterations, 1);
  EXPECT_GT(r.relative_residual, options.tolerance);
  EXPECT_NEAR(r.relative_residual, true_residual(A, X, B), 1e-9);

  // Same system, default limit: converges.
  auto full = make_linear_solver("cg");
  full->compute(A);
  full->solve(B);
  EXPECT_TRUE(full->last_report().converged);
  EXPECT_GT(full->last_report().iterations, 2);
  EXPECT_LT(full->last_report().relative_residual, 1e-9);
}

TEST(CgSolver, UsesIncompleteCholeskyOnSpdMatrices) {
  CgSolver s;
  s.compute(grid_laplacian(10, 10, 1.0, 1.0));
  EXPECT_TRUE(s.uses_incomplete_cholesky());
}

TEST(LinearSolverFactory, BuiltinsComeFirstInAStableOrder) {
  const std::vector<std::string> names = linear_solver_names();
  ASSERT_GE(names.size(), 6u);
  EXPECT_EQ(std::vector<std::string>(names.begin(), names.begin() + 6),
            (std::vector<std::string>{"cholmod", "ldlt", "cg", "cg-jacobi", "multigrid", "mg-pcg"}));
  for (const std::string& name : names) {
    EXPECT_EQ(make_linear_solver(name)->name(), name);
    EXPECT_FALSE(linear_solver_info(name).description.empty()) << name;
  }
  EXPECT_TRUE(linear_solver_info("cholmod").direct);
  EXPECT_TRUE(linear_solver_info("ldlt").direct);
  EXPECT_FALSE(linear_solver_info("cg").direct);
  EXPECT_FALSE(linear_solver_info("mg-pcg").direct);
}

TEST(LinearSolverFactory, BuiltinsCannotBeReplacedOrRemoved) {
  const auto ldlt = [](const LinearSolverOptions& o) { return make_linear_solver("ldlt", o); };
  EXPECT_THROW(register_linear_solver("cholmod", ldlt), SolverError);
  EXPECT_THROW(unregister_linear_solver("mg-pcg"), SolverError);
  EXPECT_THROW(register_linear_solver("", ldlt), SolverError);
  EXPECT_THROW(register_linear_solver("x-empty", LinearSolverFactory{}), SolverError);
  EXPECT_EQ(make_linear_solver("cholmod")->name(), "cholmod");
}

TEST(LinearSolverFactory, UserBackendIsListedReplacedAndRemoved) {
  const auto ldlt = [](const LinearSolverOptions& o) { return make_linear_solver("ldlt", o); };
  EXPECT_TRUE(register_linear_solver("x-user", ldlt, {"test backend", true}));
  const std::vector<std::string> names = linear_solver_names();
  EXPECT_EQ(names.back(), "x-user");
  EXPECT_TRUE(has_linear_solver("x-user"));
  EXPECT_EQ(linear_solver_info("x-user").description, "test backend");
  EXPECT_EQ(make_linear_solver("x-user")->name(), "ldlt");
  // Again: replaced in place, not listed twice.
  EXPECT_FALSE(register_linear_solver("x-user", ldlt, {"replaced", true}));
  EXPECT_EQ(linear_solver_names().size(), names.size());
  EXPECT_EQ(linear_solver_info("x-user").description, "replaced");
  // A factory that returns nothing is an error, not a null solver.
  register_linear_solver("x-null", [](const LinearSolverOptions&) {
    return std::unique_ptr<LinearSolver>();
  });
  EXPECT_THROW(make_linear_solver("x-null"), SolverError);
  EXPECT_TRUE(unregister_linear_solver("x-user"));
  EXPECT_TRUE(unregister_linear_solver("x-null"));
  EXPECT_FALSE(has_linear_solver("x-user"));
  EXPECT_THROW(make_linear_solver("x-user"), SolverError);
}

TEST(LinearSolverFactory, UnknownNameThrowsListingTheKnownOnes) {
  try {
    make_linear_solver("umfpack");
    FAIL() << "no SolverError for an unknown backend";
  } catch (const SolverError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("umfpack"), std::string::npos) << what;
    for (const std::string& name : linear_solver_names()) {
      EXPECT_NE(what.find(name), std::string::npos) << what;
    }
  }
}

// ---- FixedQuadratic -----------------------------------------------------------

TEST_P(Backend, QuadraticPathWithFixedEndsInterpolatesLinearly) {
  const int n = 41;
  const SpMat Q = -path_laplacian(n);
  Eigen::MatrixXd Y(2, 2);
  Y << 1.0, -2.0,  //
      3.0, 5.0;
  FixedQuadratic fq;
  fq.precompute(Q, {0, n - 1}, GetParam());
  ASSERT_TRUE(fq.ready());
  EXPECT_EQ(fq.free().size(), static_cast<std::size_t>(n - 2));
  const Eigen::MatrixXd X = fq.solve(Y);
  ASSERT_EQ(X.rows(), n);
  ASSERT_EQ(X.cols(), 2);
  for (int i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / (n - 1);
    for (int c = 0; c < 2; ++c) {
      EXPECT_NEAR(X(i, c), (1 - t) * Y(0, c) + t * Y(1, c), 1e-9) << "i=" << i << " c=" << c;
    }
  }
  EXPECT_EQ(X(0, 0), 1.0);  // known rows are copied, not solved
  EXPECT_EQ(X(n - 1, 1), 5.0);

  // New fixed values reuse the factorization.
  Eigen::MatrixXd Y2(2, 1);
  Y2 << -4.0, 0.5;
  const Eigen::MatrixXd X2 = fq.solve(Y2);
  ASSERT_EQ(X2.cols(), 1);
  for (int i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / (n - 1);
    EXPECT_NEAR(X2(i, 0), (1 - t) * -4.0 + t * 0.5, 1e-9) << "i=" << i;
  }
}

TEST_P(Backend, QuadraticKnownOrderMapsRowsOfY) {
  const int n = 11;
  const SpMat Q = -path_laplacian(n);
  FixedQuadratic fq;
  fq.precompute(Q, {n - 1, 0}, GetParam());  // Y row 0 is vertex n-1
  Eigen::MatrixXd Y(2, 1);
  Y << 10.0, 0.0;
  const Eigen::MatrixXd X = fq.solve(Y);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(X(i, 0), static_cast<double>(i), 1e-9);
}

/// Dense reference: x_f = Q_ff⁻¹(−b_f − Q_fk y), assembled entry by entry.
Eigen::MatrixXd dense_reference(const SpMat& Qs, const std::vector<int>& known,
                                const Eigen::MatrixXd& Y, const Eigen::MatrixXd& B) {
  const Eigen::MatrixXd Q = Eigen::MatrixXd(Qs);
  const int n = static_cast<int>(Q.rows());
  std::set<int> kset(known.begin(), known.end());
  std::vector<int> fr;
  for (int i = 0; i < n; ++i) {
    if (!kset.count(i)) fr.push_back(i);
  }
  const int nf = static_cast<int>(fr.size());
  const int nk = static_cast<int>(known.size());
  Eigen::MatrixXd Qff(nf, nf), Qfk(nf, nk), bf(nf, B.cols());
  for (int a = 0; a < nf; ++a) {
    for (int b = 0; b < nf; ++b) Qff(a, b) = Q(fr[a], fr[b]);
    for (int k = 0; k < nk; ++k) Qfk(a, k) = Q(fr[a], known[k]);
    bf.row(a) = B.row(fr[a]);
  }
  const Eigen::MatrixXd xf = Qff.ldlt().solve(-bf - Qfk * Y);
  Eigen::MatrixXd X(n, B.cols());
  for (int a = 0; a < nf; ++a) X.row(fr[a]) = xf.row(a);
  for (int k = 0; k < nk; ++k) X.row(known[k]) = Y.row(k);
  return X;
}

TEST_P(Backend, QuadraticLinearTermMatchesDenseReference) {
  // 4×3 grid Laplacian (PSD) plus a small mass term on some vertices.
  SpMat Q = grid_laplacian(4, 3, 1.0, 0.0);
  Q.coeffRef(1, 1) += 0.3;
  Q.coeffRef(10, 10) += 0.7;
  const std::vector<int> known = {7, 0, 5};  // unsorted, interior and corner
  Eigen::MatrixXd Y(3, 2);
  Y << 1.0, -1.0,  //
      0.5, 2.0,    //
      -2.0, 0.25;
  const Eigen::MatrixXd B = smooth_block(Q.rows(), 2, 0.9);
  const Eigen::MatrixXd ref = dense_reference(Q, known, Y, B);

  FixedQuadratic fq;
  fq.precompute(Q, known, GetParam());
  const Eigen::MatrixXd X = fq.solve(Y, B);
  EXPECT_LT(rel_error(X, ref), 1e-9);
  // Optimality on the free rows: (Q x + b)_f = 0.
  const Eigen::MatrixXd G = Eigen::MatrixXd(Q * X) + B;
  for (int f : fq.free()) EXPECT_LT(G.row(f).norm(), 1e-8) << "free row " << f;

  // Lower-only storage of Q gives the same minimiser.
  FixedQuadratic lower;
  lower.precompute(SpMat(Q.triangularView<Eigen::Lower>()), known, GetParam());
  EXPECT_LT(rel_error(lower.solve(Y, B), ref), 1e-9);

  // Without B: the pure interpolation problem, differs from the above.
  const Eigen::MatrixXd ref0 = dense_reference(Q, known, Y, Eigen::MatrixXd::Zero(Q.rows(), 2));
  EXPECT_LT(rel_error(fq.solve(Y), ref0), 1e-9);
  EXPECT_GT(rel_error(ref0, ref), 1e-3);
}

TEST_P(Backend, QuadraticAllKnownReturnsY) {
  const int n = 5;
  const SpMat Q = -path_laplacian(n);
  FixedQuadratic fq;
  fq.precompute(Q, {3, 1, 4, 0, 2}, GetParam());
  EXPECT_TRUE(fq.free().empty());
  Eigen::MatrixXd Y(5, 1);
  Y << 30, 10, 40, 0, 20;
  const Eigen::MatrixXd X = fq.solve(Y, Eigen::MatrixXd::Ones(n, 1));
  for (int i = 0; i < n; ++i) EXPECT_EQ(X(i, 0), 10.0 * i);
}

TEST_P(Backend, QuadraticNoKnownIsAPlainSolve) {
  const SpMat Q = grid_laplacian(7, 7, 1.0, 0.5);
  const Eigen::MatrixXd B = smooth_block(Q.rows(), 2);
  FixedQuadratic fq;
  fq.precompute(Q, {}, GetParam());
  const Eigen::MatrixXd X = fq.solve(Eigen::MatrixXd(), B);
  ASSERT_EQ(X.cols(), 2);
  EXPECT_LT(true_residual(Q, X, -B), 1e-9);  // Q x = −b
  EXPECT_LT(fq.last_report().relative_residual, 1e-9);
}

TEST_P(Backend, QuadraticSingularFreeBlockThrows) {
  const int n = 12;
  const SpMat Q = -path_laplacian(n);
  FixedQuadratic fq;
  if (!is_direct(GetParam())) {
    // Documented: cg cannot tell singular from SPD when the diagonal is
    // positive (a multigrid may, at its coarsest level); but an isolated
    // free vertex (zero diagonal) is caught.
    maybe_not_spd([&] { fq.precompute(Q, {}, GetParam()); });
    SpMat isolated = Q;
    isolated.coeffRef(n - 1, n - 2) = 0.0;
    isolated.coeffRef(n - 2, n - 1) = 0.0;
    isolated.coeffRef(n - 2, n - 2) = 1.0;
    isolated.coeffRef(n - 1, n - 1) = 0.0;
    isolated.prune(0.0);
    EXPECT_THROW(fq.precompute(isolated, {0}, GetParam()), SolverError);
    EXPECT_FALSE(fq.ready());
    return;
  }
  try {
    fq.precompute(Q, {}, GetParam());
    FAIL() << "no SolverError for a singular Q with nothing fixed";
  } catch (const SolverError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("free block"), std::string::npos) << what;
    EXPECT_NE(what.find("no fixed vertex"), std::string::npos) << what;
  }
  EXPECT_FALSE(fq.ready());
  EXPECT_THROW(fq.solve(Eigen::MatrixXd(0, 1)), SolverError);

  // Two components (two paths), only the first has a fixed vertex.
  std::vector<Trip> t;
  for (int i = 0; i + 1 < n; ++i) {
    if (i == n / 2 - 1) continue;  // cut between the halves
    t.emplace_back(i, i + 1, -1.0);
    t.emplace_back(i + 1, i, -1.0);
    t.emplace_back(i, i, 1.0);
    t.emplace_back(i + 1, i + 1, 1.0);
  }
  SpMat two(n, n);
  two.setFromTriplets(t.begin(), t.end());
  EXPECT_THROW(fq.precompute(two, {0}, GetParam()), SolverError);
  fq.precompute(two, {0, n - 1}, GetParam());  // both components fixed: fine
  EXPECT_TRUE(fq.ready());
}

TEST_P(Backend, QuadraticRejectsInvalidInput) {
  const int n = 6;
  const SpMat Q = -path_laplacian(n);
  FixedQuadratic fq;
  EXPECT_FALSE(fq.ready());
  EXPECT_THROW(fq.solve(Eigen::MatrixXd(0, 1)), SolverError) << "before precompute";
  EXPECT_THROW(fq.precompute(Q, {0, 0}, GetParam()), SolverError) << "duplicate";
  EXPECT_THROW(fq.precompute(Q, {0, n}, GetParam()), SolverError) << "out of range";
  EXPECT_THROW(fq.precompute(Q, {-1}, GetParam()), SolverError) << "negative";
  EXPECT_THROW(fq.precompute(SpMat(3, 4), {0}, GetParam()), SolverError) << "not square";
  EXPECT_THROW(fq.precompute(Q, {0}, "nope"), SolverError) << "unknown backend";
  EXPECT_FALSE(fq.ready());

  fq.precompute(Q, {0, n - 1}, GetParam());
  EXPECT_THROW(fq.solve(Eigen::MatrixXd::Ones(3, 1)), SolverError) << "Y rows";
  EXPECT_THROW(fq.solve(Eigen::MatrixXd::Ones(2, 2), Eigen::MatrixXd::Ones(n, 3)), SolverError)
      << "B columns";
  EXPECT_THROW(fq.solve(Eigen::MatrixXd::Ones(2, 2), Eigen::MatrixXd::Ones(n - 1, 2)), SolverError)
      << "B rows";
  Eigen::MatrixXd Ynan = Eigen::MatrixXd::Ones(2, 1);
  Ynan(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fq.solve(Ynan), SolverError) << "NaN in Y";
  // Still usable.
  const Eigen::MatrixXd X = fq.solve(Eigen::MatrixXd::Ones(2, 1));
  EXPECT_NEAR((X - Eigen::MatrixXd::Ones(n, 1)).norm(), 0.0, 1e-9);
}

}  // namespace
}  // namespace blend::solvers
