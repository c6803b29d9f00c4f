// Tests of solvers/deform/anderson.h on affine fixed-point maps G(x) = T x + c,
// whose fixed point x* = (I − T)⁻¹ c is known: with a full history the
// accelerated iteration reaches x* in at most dimension + 1 steps (the
// GMRES property), a short history still beats the plain iteration by
// orders of magnitude on a slow contraction, the result does not depend on
// the thread count, and bad arguments throw.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstring>
#include <random>
#include <stdexcept>

#include "solvers/deform/anderson.h"

namespace blend::solvers {
namespace {

struct Affine {
  Eigen::MatrixXd T;
  Eigen::VectorXd c, fixed_point;
};

/// T symmetric with eigenvalues spread in [−0.3, rho]; a slow contraction
/// when rho is near 1.
Affine slow_contraction(int n, double rho, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd Q = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return normal(rng); });
  Q = Eigen::HouseholderQR<Eigen::MatrixXd>(Q).householderQ();
  Eigen::VectorXd lambda = Eigen::VectorXd::LinSpaced(n, -0.3, rho);
  Affine a;
  a.T = Q * lambda.asDiagonal() * Q.transpose();
  a.c = Eigen::VectorXd::NullaryExpr(n, [&] { return normal(rng); });
  a.fixed_point = (Eigen::MatrixXd::Identity(n, n) - a.T).lu().solve(a.c);
  return a;
}

double error_after(const Affine& a, int history, int steps) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(a.c.size());
  if (history == 0) {
    for (int k = 0; k < steps; ++k) x = a.T * x + a.c;
  } else {
    AndersonAccelerator aa(x.size(), history);
    for (int k = 0; k < steps; ++k) x = aa.step(x, a.T * x + a.c);
  }
  return (x - a.fixed_point).norm() / a.fixed_point.norm();
}

TEST(Anderson, FullHistoryFindsTheFixedPointOfAnAffineMap) {
  const int n = 12;
  const Affine a = slow_contraction(n, 0.99, 3);
  // Plain iteration: still far away after n + 2 steps (0.99^14 ≈ 0.87).
  EXPECT_GT(error_after(a, 0, n + 2), 0.1);
  EXPECT_LT(error_after(a, n, n + 2), 1e-8);
}

TEST(Anderson, ShortHistoryBeatsThePlainIteration) {
  const Affine a = slow_contraction(200, 0.995, 5);
  const double plain = error_after(a, 0, 80);
  const double accelerated = error_after(a, 5, 80);
  EXPECT_GT(plain, 0.1);
  EXPECT_LT(accelerated, 0.05 * plain) << "plain " << plain << ", Anderson " << accelerated;
}

TEST(Anderson, FirstStepReturnsTheMapValueAndResetForgets) {
  AndersonAccelerator aa(3, 2);
  const Eigen::Vector3d x(1, 2, 3), g(4, 5, 6);
  EXPECT_EQ(aa.step(x, g), g);
  EXPECT_EQ(aa.history_used(), 0);
  aa.step(g, Eigen::Vector3d(5, 5, 5));
  EXPECT_EQ(aa.history_used(), 1);
  aa.reset();
  EXPECT_EQ(aa.history_used(), 0);
  EXPECT_EQ(aa.step(x, g), g);
}

TEST(Anderson, ResultDoesNotDependOnTheThreadCount) {
  // Diagonal contraction on 50,000 unknowns: several blocks of the kernels.
  const Eigen::Index n = 50000;
  const Eigen::VectorXd d = Eigen::VectorXd::LinSpaced(n, 0.1, 0.98);
  const Eigen::VectorXd c = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
  std::vector<Eigen::VectorXd> out;
  for (int threads : {1, 2, 3}) {
    AndersonAccelerator aa(n, 4, threads);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < 30; ++k) x = aa.step(x, (d.array() * x.array()).matrix() + c);
    out.push_back(x);
  }
  for (std::size_t k = 1; k < out.size(); ++k)
    EXPECT_EQ(0, std::memcmp(out[k].data(), out[0].data(), sizeof(double) * n));
  const Eigen::VectorXd star = (c.array() / (1.0 - d.array())).matrix();
  Eigen::VectorXd plain = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < 30; ++k) plain = (d.array() * plain.array()).matrix() + c;
  const double e_plain = (plain - star).norm() / star.norm();
  const double e_aa = (out[0] - star).norm() / star.norm();
  EXPECT_LT(e_aa, 0.05 * e_plain) << "plain " << e_plain << ", Anderson " << e_aa;
}

TEST(Anderson, RepeatedMapValuesDoNotBreakTheSolve) {
  // A stalled iteration (zero differences) must not produce NaN.
  AndersonAccelerator aa(4, 3);
  const Eigen::Vector4d x(1, 1, 1, 1);
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd& y = aa.step(x, x);
    ASSERT_TRUE(y.allFinite());
    EXPECT_EQ(y, x);
  }
}

TEST(Anderson, InvalidArgumentsThrow) {
  EXPECT_THROW(AndersonAccelerator(10, 0), std::invalid_argument);
  EXPECT_THROW(AndersonAccelerator(10, 2, 0), std::invalid_argument);
  EXPECT_THROW(AndersonAccelerator(-1, 2), std::invalid_argument);
  AndersonAccelerator aa(3, 2);
  EXPECT_THROW(aa.step(Eigen::Vector2d(1, 2), Eigen::Vector3d(1, 2, 3)), std::invalid_argument);
}

}  // namespace
}  // namespace blend::solvers
