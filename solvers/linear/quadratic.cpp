#include "solvers/linear/quadratic.h"

#include <cmath>
#include <sstream>

namespace blend::solvers {

namespace {

[[noreturn]] void fail(const std::string& what) { throw SolverError("FixedQuadratic: " + what); }

const SolveReport& empty_report() {
  static const SolveReport report{};
  return report;
}

}  // namespace

void FixedQuadratic::precompute(const SpMat& Q, const std::vector<int>& known,
                                const std::string& backend, const LinearSolverOptions& options) {
  // Build everything in locals; commit only on success (strong guarantee).
  solver_.reset();
  if (Q.rows() != Q.cols()) {
    fail("Q is not square (" + std::to_string(Q.rows()) + "x" + std::to_string(Q.cols()) + ")");
  }
  const Eigen::Index n = Q.rows();
  // slot[i] = -1 - k for i = known[k]; afterwards free i get their position
  // among the free unknowns (>= 0) in increasing order.
  std::vector<Eigen::Index> slot(static_cast<std::size_t>(n), 0);
  for (std::size_t k = 0; k < known.size(); ++k) {
    const int i = known[k];
    if (i < 0 || i >= n) {
      fail("known index " + std::to_string(i) + " (entry " + std::to_string(k) +
           ") is out of range [0, " + std::to_string(n) + ")");
    }
    if (slot[static_cast<std::size_t>(i)] < 0) {
      fail("known index " + std::to_string(i) + " is listed twice");
    }
    slot[static_cast<std::size_t>(i)] = -1 - static_cast<Eigen::Index>(k);
  }
  std::vector<int> free_idx;
  free_idx.reserve(static_cast<std::size_t>(n) - known.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    if (slot[static_cast<std::size_t>(i)] == 0) {
      slot[static_cast<std::size_t>(i)] = static_cast<Eigen::Index>(free_idx.size());
      free_idx.push_back(static_cast<int>(i));
    }
  }
  const auto nf = static_cast<Eigen::Index>(free_idx.size());
  const auto nk = static_cast<Eigen::Index>(known.size());

  // One pass over Q's lower triangle. Free indices are increasing, so a
  // lower entry (r >= c) of two free unknowns stays lower in Q_ff; a
  // free/known pair feeds Q_fk from either side (Q symmetric).
  std::vector<Eigen::Triplet<double>> ff, fk;
  ff.reserve(static_cast<std::size_t>(Q.nonZeros() / 2 + n));
  fk.reserve(known.size() * 8);
  for (Eigen::Index c = 0; c < Q.outerSize(); ++c) {
    const Eigen::Index sc = slot[static_cast<std::size_t>(c)];
    for (SpMat::InnerIterator it(Q, c); it; ++it) {
      const Eigen::Index r = it.row();
      if (r < c) continue;
      if (!std::isfinite(it.value())) {
        std::ostringstream os;
        os << "Q has a non-finite entry Q(" << r << "," << c << ") = " << it.value();
        fail(os.str());
      }
      const Eigen::Index sr = slot[static_cast<std::size_t>(r)];
      if (sr >= 0 && sc >= 0) {
        ff.emplace_back(sr, sc, it.value());
      } else if (sr >= 0) {
        fk.emplace_back(sr, -1 - sc, it.value());
      } else if (sc >= 0 && r != c) {
        fk.emplace_back(sc, -1 - sr, it.value());
      }
    }
  }
  SpMat Qff(nf, nf), Qfk(nf, nk);
  Qff.setFromTriplets(ff.begin(), ff.end());
  Qfk.setFromTriplets(fk.begin(), fk.end());

  std::unique_ptr<LinearSolver> solver = make_linear_solver(backend, options);
  try {
    solver->compute(Qff);
  } catch (const SolverError& e) {
    fail("the free block Q_ff (" + std::to_string(nf) + " of " + std::to_string(n) +
         " unknowns free, " + std::to_string(nk) +
         " fixed) is singular or indefinite, so the minimiser is not unique (e.g. a connected "
         "component has no fixed vertex): " + e.what());
  }
  n_ = n;
  known_ = known;
  free_ = std::move(free_idx);
  Qfk_ = std::move(Qfk);
  solver_ = std::move(solver);
}

Eigen::MatrixXd FixedQuadratic::solve(const Eigen::MatrixXd& Y, const Eigen::MatrixXd& B) {
  if (!ready()) fail("solve() called before a successful precompute()");
  const auto nk = static_cast<Eigen::Index>(known_.size());
  if (Y.rows() != nk) {
    fail("Y has " + std::to_string(Y.rows()) + " rows, expected one per known index (" +
         std::to_string(nk) + ")");
  }
  // Column count: Y's; with nothing fixed, Y may be 0x0 and B decides.
  Eigen::Index c = Y.cols();
  if (B.size() != 0) {
    if (nk == 0 && Y.cols() == 0) c = B.cols();
    if (B.rows() != n_ || B.cols() != c) {
      fail("B is " + std::to_string(B.rows()) + "x" + std::to_string(B.cols()) +
           ", expected empty or " + std::to_string(n_) + "x" + std::to_string(c) +
           " (n x the columns of Y)");
    }
  }
  if (!Y.allFinite()) fail("Y has non-finite entries");
  if (!B.allFinite()) fail("B has non-finite entries");

  // rhs_f = −b_f − Q_fk y
  const auto nf = static_cast<Eigen::Index>(free_.size());
  Eigen::MatrixXd rhs(nf, c);
  if (B.size() != 0) {
    for (Eigen::Index f = 0; f < nf; ++f) rhs.row(f) = -B.row(free_[static_cast<std::size_t>(f)]);
  } else {
    rhs.setZero();
  }
  if (nk > 0) rhs.noalias() -= Qfk_ * Y;
  const Eigen::MatrixXd Xf = solver_->solve(rhs);

  Eigen::MatrixXd X(n_, c);
  for (Eigen::Index f = 0; f < nf; ++f) X.row(free_[static_cast<std::size_t>(f)]) = Xf.row(f);
  for (Eigen::Index k = 0; k < nk; ++k) X.row(known_[static_cast<std::size_t>(k)]) = Y.row(k);
  return X;
}

const SolveReport& FixedQuadratic::last_report() const {
  return solver_ ? solver_->last_report() : empty_report();
}

}  // namespace blend::solvers
