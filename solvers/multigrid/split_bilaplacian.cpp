#include "solvers/multigrid/split_bilaplacian.h"

#include <algorithm>
#include <cmath>
#include <vector>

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
  if (split.boundary_aggregate < 1) fail("boundary_aggregate must be >= 1");
  if (split.max_boundary_columns < 1) fail("max_boundary_columns must be >= 1");
  if (hierarchy_) hierarchy_->validate();
}

SplitBiLaplacianSolver::~SplitBiLaplacianSolver() = default;

void SplitBiLaplacianSolver::set_boundary(const SpMat& L_fk, const Eigen::VectorXd& mass_fixed) {
  if (L_fk.rows() != K_.rows()) {
    fail("L_fk has " + std::to_string(L_fk.rows()) + " rows, K has " + std::to_string(K_.rows()));
  }
  if (mass_fixed.size() != L_fk.cols()) fail("mass_fixed size differs from L_fk's columns");
  if (!mass_fixed.allFinite() || (mass_fixed.size() > 0 && !(mass_fixed.minCoeff() > 0.0))) {
    fail("mass_fixed must be finite and positive");
  }
  SpMat U = L_fk;
  U.makeCompressed();
  if (!Eigen::Map<const Eigen::VectorXd>(U.valuePtr(), U.nonZeros()).allFinite()) {
    fail("L_fk has non-finite entries");
  }
  // The fixed vertices next to free ones, and which of them are neighbours
  // along the boundary (they share a free neighbour).
  std::vector<int> active;
  for (Eigen::Index j = 0; j < U.cols(); ++j)
    if (U.outerIndexPtr()[j + 1] > U.outerIndexPtr()[j]) active.push_back(static_cast<int>(j));
  const auto r = static_cast<Eigen::Index>(active.size());
  std::vector<int> slot(static_cast<std::size_t>(U.cols()), -1);
  for (Eigen::Index a = 0; a < r; ++a) slot[static_cast<std::size_t>(active[a])] = static_cast<int>(a);
  const Eigen::SparseMatrix<double, Eigen::RowMajor> rows = U;  // a free vertex's fixed neighbours
  std::vector<std::vector<int>> neighbours(static_cast<std::size_t>(r));
  std::vector<int> row;
  for (Eigen::Index i = 0; i < rows.outerSize(); ++i) {
    row.clear();
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(rows, i); it; ++it)
      row.push_back(slot[static_cast<std::size_t>(it.col())]);
    for (int a : row)
      for (int b : row)
        if (a != b) neighbours[static_cast<std::size_t>(a)].push_back(b);
  }
  // Greedy breadth-first aggregates of `size` boundary vertices.
  const Eigen::Index size = std::max<Eigen::Index>(
      split_.boundary_aggregate, (r + split_.max_boundary_columns - 1) / split_.max_boundary_columns);
  std::vector<int> aggregate(static_cast<std::size_t>(r), -1), queue;
  int columns = 0;
  for (Eigen::Index s = 0; s < r; ++s) {
    if (aggregate[static_cast<std::size_t>(s)] >= 0) continue;
    queue.assign(1, static_cast<int>(s));
    aggregate[static_cast<std::size_t>(s)] = columns;
    Eigen::Index taken = 1;
    for (std::size_t h = 0; h < queue.size() && taken < size; ++h)
      for (int b : neighbours[static_cast<std::size_t>(queue[h])]) {
        if (taken >= size) break;
        if (aggregate[static_cast<std::size_t>(b)] >= 0) continue;
        aggregate[static_cast<std::size_t>(b)] = columns;
        queue.push_back(b);
        ++taken;
      }
    ++columns;
  }
  std::vector<Eigen::Triplet<double>> t;
  boundary_mass_ = Eigen::VectorXd::Zero(columns);
  for (Eigen::Index a = 0; a < r; ++a) {
    const int j = active[static_cast<std::size_t>(a)];
    const int c = aggregate[static_cast<std::size_t>(a)];
    boundary_mass_[c] += mass_fixed[j];
    for (SpMat::InnerIterator it(U, j); it; ++it) t.emplace_back(it.row(), c, it.value());
  }
  boundary_coupling_ = SpMat(U.rows(), columns);
  boundary_coupling_.setFromTriplets(t.begin(), t.end());
  W_.resize(0, 0);
  boundary_pending_ = columns > 0;
  if (inner_ && boundary_pending_) build_boundary();
}

void SplitBiLaplacianSolver::build_boundary() {
  boundary_pending_ = false;
  // W = K⁻¹ M_f K⁻¹ (L_fk P), four columns at a time (the inner solver's
  // block width), so that only W itself is n × columns.
  const Eigen::Index n = boundary_coupling_.rows(), columns = boundary_coupling_.cols();
  W_.resize(n, columns);
  for (Eigen::Index c = 0; c < columns; c += 4) {
    const Eigen::Index k = std::min<Eigen::Index>(4, columns - c);
    Eigen::MatrixXd Y = inner_->solve(Eigen::MatrixXd(boundary_coupling_.middleCols(c, k)));
    Y = mass_.asDiagonal() * Y;
    W_.middleCols(c, k) = inner_->solve(Y);
  }
  Eigen::MatrixXd H = boundary_coupling_.transpose() * W_;
  H = 0.5 * (H + H.transpose());  // the inner solves' tolerance leaves it slightly asymmetric
  H.diagonal() += boundary_mass_;
  H_.compute(H);
  if (H_.info() != Eigen::Success) {
    W_.resize(0, 0);
    fail("boundary correction is not positive definite (inner solves too inexact?)");
  }
}

Eigen::VectorXd SplitBiLaplacianSolver::precondition(const Eigen::VectorXd& r) {
  Eigen::VectorXd y = inner_->solve(r);
  inner_iterations_ += inner_->last_report().iterations;
  y = mass_.cwiseProduct(y);
  Eigen::VectorXd z = inner_->solve(y);
  inner_iterations_ += inner_->last_report().iterations;
  if (W_.cols() > 0) z.noalias() -= W_ * H_.solve(W_.transpose() * r);
  return z;
}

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
  if (boundary_pending_) build_boundary();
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
      const bool replace = split_.residual_replacement > 0 && it % split_.residual_replacement == 0;
      if (replace) r = b - Q_ * x;  // keeps the recurrence from drifting off the true residual
      double rel = r.norm() / bn;
      if (rel <= o.tolerance && !replace) {  // confirm with the true residual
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
