#include "solvers/multigrid/split_bilaplacian.h"

#include <cmath>

namespace blend::solvers {

SplitBiLaplacianSolver::SplitBiLaplacianSolver(const LinearSolverOptions& options, SpMat K,
                                               Eigen::VectorXd mass_free,
                                               std::optional<MultigridHierarchy> hierarchy,
                                               const SplitBiLaplacianOptions& split)
    : SpdSolverBase(options),
      K_(std::move(K)),
      mass_(std::move(mass_free)),
      hierarchy_(std::move(hierarchy)),
      split_(split) {
  if (K_.rows() != K_.cols()) fail("K is not square");
  if (mass_.size() != K_.rows()) fail("mass_free size differs from K");
  if (!mass_.allFinite() || (mass_.size() > 0 && !(mass_.minCoeff() > 0.0))) {
    fail("mass_free must be finite and positive");
  }
  if (!(split.inner_tolerance > 0.0 && split.inner_tolerance < 1.0)) {
    fail("inner_tolerance must be in (0, 1)");
  }
  if (split.default_max_iterations < 1) fail("default_max_iterations must be >= 1");
  if (split.residual_replacement < 0) fail("residual_replacement must be >= 0");
  if (hierarchy_) hierarchy_->validate();
}

SplitBiLaplacianSolver::~SplitBiLaplacianSolver() = default;

void SplitBiLaplacianSolver::analyze_lower(const SpMat& lower) {
  if (lower.rows() != K_.rows()) {
    fail("system has " + std::to_string(lower.rows()) + " unknowns, K has " +
         std::to_string(K_.rows()));
  }
}

void SplitBiLaplacianSolver::factor_lower(const SpMat& lower) {
  Q_ = lower.selfadjointView<Eigen::Lower>();
  if (!inner_) {
    LinearSolverOptions io;
    io.tolerance = split_.inner_tolerance;
    MultigridOptions mo = split_.inner;
    mo.pcg = true;
    inner_ = hierarchy_ ? std::make_unique<MultigridSolver>(io, mo, *hierarchy_)
                        : std::make_unique<MultigridSolver>(io, mo);
    inner_->compute(K_);
  }
}

Eigen::MatrixXd SplitBiLaplacianSolver::solve_factored(const Eigen::MatrixXd& B) {
  const LinearSolverOptions& o = options();
  const int max_it = o.max_iterations > 0 ? o.max_iterations : split_.default_max_iterations;
  const Eigen::Index n = B.rows();
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(n, B.cols());
  history_.assign(static_cast<std::size_t>(B.cols()), {});
  inner_iterations_ = 0;
  report_.converged = true;
  report_.iterations = 0;
  auto precondition = [&](const Eigen::VectorXd& r) {
    Eigen::VectorXd y = inner_->solve(r);
    inner_iterations_ += inner_->last_report().iterations;
    y = mass_.cwiseProduct(y);
    Eigen::VectorXd z = inner_->solve(y);
    inner_iterations_ += inner_->last_report().iterations;
    return z;
  };
  for (Eigen::Index c = 0; c < B.cols(); ++c) {
    const Eigen::VectorXd b = B.col(c);
    const double bn = b.norm();
    if (bn == 0.0) continue;
    std::vector<double>& hist = history_[static_cast<std::size_t>(c)];
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n), r = b;
    Eigen::VectorXd z = precondition(r), p = z, q(n), r_old(n);
    double rz = r.dot(z);
    bool ok = false;
    int it = 0;
    while (it < max_it) {
      q.noalias() = Q_ * p;
      const double pq = p.dot(q);
      if (!(pq > 0.0) || !std::isfinite(rz)) break;
      const double alpha = rz / pq;
      x.noalias() += alpha * p;
      r_old = r;
      r.noalias() -= alpha * q;
      ++it;
      if (split_.residual_replacement > 0 && it % split_.residual_replacement == 0) {
        r = b - Q_ * x;  // keeps the recurrence from drifting off the true residual
      }
      double rel = r.norm() / bn;
      if (rel <= o.tolerance) {  // confirm with the true residual
        r = b - Q_ * x;
        rel = r.norm() / bn;
      }
      hist.push_back(rel);
      if (!std::isfinite(rel)) break;
      if (rel <= o.tolerance) {
        ok = true;
        break;
      }
      z = precondition(r);
      const double beta = std::max(0.0, z.dot(r - r_old) / rz);  // Polak–Ribière
      rz = r.dot(z);
      p = z + beta * p;
    }
    X.col(c) = x;
    report_.converged = report_.converged && ok;
    report_.iterations = std::max(report_.iterations, it);
  }
  return X;
}

}  // namespace blend::solvers
