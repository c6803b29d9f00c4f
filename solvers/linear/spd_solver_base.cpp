#include "solvers/linear/spd_solver_base.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace blend::solvers {

namespace {

std::string shape(Eigen::Index rows, Eigen::Index cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

/// Lower triangle of A, compressed, entries in A's order (sorted for a
/// sorted A), its arrays exactly nnz long. Eigen's triangularView
/// assignment reserves about 1.6× the entries while it extracts, which
/// raised every backend's peak.
SpMat lower_triangle(const SpMat& A) {
  const Eigen::Index n = A.cols();
  SpMat L(A.rows(), n);
  Eigen::Index nnz = 0;
  for (Eigen::Index j = 0; j < n; ++j)
    for (SpMat::InnerIterator it(A, j); it; ++it) nnz += it.row() >= j ? 1 : 0;
  L.resizeNonZeros(nnz);
  int* outer = L.outerIndexPtr();
  int* inner = L.innerIndexPtr();
  double* values = L.valuePtr();
  int q = 0;
  outer[0] = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      if (it.row() < j) continue;
      inner[q] = static_cast<int>(it.row());
      values[q++] = it.value();
    }
    outer[j + 1] = q;
  }
  return L;
}

/// FNV-1a over the outer and inner index arrays (compressed L).
std::uint64_t pattern_hash(const SpMat& L) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const int* p, Eigen::Index n) {
    for (Eigen::Index i = 0; i < n; ++i) {
      h ^= static_cast<std::uint32_t>(p[i]);
      h *= 1099511628211ull;
    }
  };
  mix(L.outerIndexPtr(), L.outerSize() + 1);
  mix(L.innerIndexPtr(), L.nonZeros());
  return h;
}

bool same_pattern(const SpMat& a, const SpMat& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols() || a.nonZeros() != b.nonZeros()) {
    return false;
  }
  return std::equal(a.outerIndexPtr(), a.outerIndexPtr() + a.outerSize() + 1, b.outerIndexPtr()) &&
         std::equal(a.innerIndexPtr(), a.innerIndexPtr() + a.nonZeros(), b.innerIndexPtr());
}

/// Per-column ‖r_j‖/‖b_j‖ (‖r_j‖ for a zero column b_j).
Eigen::VectorXd relative_residuals(const Eigen::MatrixXd& R, const Eigen::MatrixXd& B) {
  Eigen::VectorXd res(B.cols());
  for (Eigen::Index j = 0; j < B.cols(); ++j) {
    const double bn = B.col(j).norm();
    const double rn = R.col(j).norm();
    res[j] = bn > 0.0 ? rn / bn : rn;
  }
  return res;
}

/// Max that propagates NaN (a NaN residual must not look converged).
double max_residual(const Eigen::VectorXd& res) {
  double m = 0.0;
  for (Eigen::Index j = 0; j < res.size(); ++j) {
    if (std::isnan(res[j])) return res[j];
    m = std::max(m, res[j]);
  }
  return m;
}

}  // namespace

SpdSolverBase::SpdSolverBase(const LinearSolverOptions& options) : options_(options) {
  if (!std::isfinite(options.tolerance) || options.tolerance <= 0.0) {
    throw SolverError("LinearSolverOptions: tolerance must be finite and > 0, got " +
                      std::to_string(options.tolerance));
  }
  if (options.max_iterations < 0) {
    throw SolverError("LinearSolverOptions: max_iterations must be >= 0 (0: 2n), got " +
                      std::to_string(options.max_iterations));
  }
  if (!std::isfinite(options.refinement_threshold) || options.refinement_threshold < 0.0) {
    throw SolverError("LinearSolverOptions: refinement_threshold must be finite and >= 0, got " +
                      std::to_string(options.refinement_threshold));
  }
  if (options.max_refinement_steps < 0) {
    throw SolverError("LinearSolverOptions: max_refinement_steps must be >= 0, got " +
                      std::to_string(options.max_refinement_steps));
  }
  if (options.num_threads < 0) {
    throw SolverError("LinearSolverOptions: num_threads must be >= 0 (0: hardware), got " +
                      std::to_string(options.num_threads));
  }
}

void SpdSolverBase::fail(const std::string& what) const {
  throw SolverError(name() + ": " + what);
}

void SpdSolverBase::analyze(const SpMat& A) {
  factored_ = false;
  if (A.rows() != A.cols()) fail("matrix is not square (" + shape(A.rows(), A.cols()) + ")");
  SpMat L = lower_triangle(A);
  SpMat().swap(lower_);  // the previous matrix is not needed during the analysis
  if (L.rows() > 0) analyze_lower(L);
  lower_.swap(L);
  n_ = lower_.rows();
  pattern_nnz_ = lower_.nonZeros();
  pattern_hash_ = keeps_matrix() ? pattern_hash(lower_) : 0;
  analyzed_ = true;
  ++analyses_;
}

void SpdSolverBase::factor(const SpMat& A) {
  factored_ = false;
  if (A.rows() != A.cols()) fail("matrix is not square (" + shape(A.rows(), A.cols()) + ")");
  SpMat L = lower_triangle(A);
  const Eigen::Index n = L.rows();
  const int* outer = L.outerIndexPtr();
  const int* inner = L.innerIndexPtr();
  const double* values = L.valuePtr();
  for (Eigen::Index j = 0; j < n; ++j) {
    // Lower triangle, sorted: the diagonal, when stored, opens column j.
    const bool has_diag = outer[j] < outer[j + 1] && inner[outer[j]] == j;
    const double d = has_diag ? values[outer[j]] : 0.0;
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      if (!std::isfinite(values[p])) {
        std::ostringstream os;
        os << "matrix has a non-finite entry A(" << inner[p] << "," << j << ") = " << values[p];
        fail(os.str());
      }
    }
    if (!(d > 0.0)) {
      std::ostringstream os;
      os << "matrix is not positive definite (diagonal entry A(" << j << "," << j << ") = " << d
         << (has_diag ? "" : ", not stored") << ")";
      fail(os.str());
    }
  }
  if (!analyzed_ || !same_pattern_as_analysed(L)) {
    analyze(L);  // L is already lower: cheap re-extraction, then the ordering
  }
  lower_.swap(L);
  SpMat().swap(L);  // the previous copy is freed before the backend's work
  if (keeps_matrix()) {  // the backend takes the lower triangle and keeps its own A
    SpMat owned;
    owned.swap(lower_);
    if (n_ > 0) factor_lower_owned(std::move(owned));
  } else if (n_ > 0) {
    factor_lower(lower_);
  }
  factored_ = true;
}

bool SpdSolverBase::same_pattern_as_analysed(const SpMat& L) const {
  if (!keeps_matrix()) return same_pattern(L, lower_);
  return L.rows() == n_ && L.nonZeros() == pattern_nnz_ && pattern_hash(L) == pattern_hash_;
}

Eigen::MatrixXd SpdSolverBase::own_residual(const Eigen::MatrixXd&, const Eigen::MatrixXd&) const {
  fail("backend keeps its matrix but does not compute residuals");
}

Eigen::MatrixXd SpdSolverBase::residual(const Eigen::MatrixXd& B, const Eigen::MatrixXd& X) const {
  if (keeps_matrix()) return own_residual(B, X);
  Eigen::MatrixXd R = B;
  R.noalias() -= lower_.selfadjointView<Eigen::Lower>() * X;
  return R;
}

void SpdSolverBase::refine(const Eigen::MatrixXd& B, Eigen::MatrixXd& X, Eigen::VectorXd& res) {
  for (int step = 0; step < options_.max_refinement_steps; ++step) {
    std::vector<Eigen::Index> cols;
    for (Eigen::Index j = 0; j < res.size(); ++j) {
      if (!(res[j] <= options_.refinement_threshold)) cols.push_back(j);
    }
    if (cols.empty()) return;
    const Eigen::MatrixXd Bc = B(Eigen::all, cols);
    Eigen::MatrixXd Xc = X(Eigen::all, cols);
    Xc += solve_factored(residual(Bc, Xc));
    const Eigen::VectorXd rc = relative_residuals(residual(Bc, Xc), Bc);
    ++report_.refinement_steps;
    bool improved = false;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      if (rc[c] < res[cols[c]]) {  // keep a step only where it helped
        X.col(cols[c]) = Xc.col(c);
        res[cols[c]] = rc[c];
        improved = true;
      }
    }
    if (!improved) return;
  }
}

Eigen::MatrixXd SpdSolverBase::solve(const Eigen::MatrixXd& B) {
  if (!factored_) fail("solve() called before a successful factor()");
  if (B.rows() != n_) {
    fail("right-hand side has " + std::to_string(B.rows()) + " rows, the system has " +
         std::to_string(n_) + " unknowns");
  }
  if (!B.allFinite()) fail("right-hand side has non-finite entries");
  report_ = SolveReport{};
  if (n_ == 0 || B.cols() == 0) {
    report_.iterations = 0;
    return Eigen::MatrixXd::Zero(n_, B.cols());
  }
  Eigen::MatrixXd X = solve_factored(B);
  Eigen::VectorXd res = relative_residuals(residual(B, X), B);
  if (is_direct()) {
    report_.converged = true;
    report_.iterations = 1;
    refine(B, X, res);
  }
  report_.relative_residual = max_residual(res);
  if (std::isnan(report_.relative_residual)) report_.converged = false;
  return X;
}

}  // namespace blend::solvers
