#include "solvers/deform/anderson.h"

#include <Eigen/QR>
#include <stdexcept>
#include <string>

#include "solvers/common/parallel.h"

namespace blend::solvers {

namespace {
/// Entries per block of the vector kernels (fixed: the reduction order must
/// not depend on the thread count).
constexpr Eigen::Index kBlock = 8192;
}  // namespace

AndersonAccelerator::AndersonAccelerator(Eigen::Index size, int history, int threads)
    : n_(size), m_(history), threads_(threads) {
  if (size < 0) throw std::invalid_argument("Anderson: size must be >= 0");
  if (history < 1) {
    throw std::invalid_argument("Anderson: history must be >= 1 (got " + std::to_string(history) +
                                ")");
  }
  if (threads < 1) throw std::invalid_argument("Anderson: threads must be >= 1");
  dF_.resize(n_, m_);
  dG_.resize(n_, m_);
  gram_.setZero(m_, m_);
  f_prev_.resize(n_);
  g_prev_.resize(n_);
  out_.resize(n_);
}

void AndersonAccelerator::reset() {
  used_ = 0;
  next_ = 0;
  has_previous_ = false;
}

const Eigen::VectorXd& AndersonAccelerator::step(const Eigen::Ref<const Eigen::VectorXd>& x,
                                                 const Eigen::Ref<const Eigen::VectorXd>& g) {
  if (x.size() != n_ || g.size() != n_) {
    throw std::invalid_argument("Anderson: step() expects vectors of size " + std::to_string(n_));
  }
  const std::size_t num_blocks = static_cast<std::size_t>((n_ + kBlock - 1) / kBlock);
  const int j = next_;
  const bool add = has_previous_;
  const int used_after = add ? std::min(used_ + 1, m_) : used_;
  // Pass 1: f = g − x; the new difference column j (dF_j = f − f_prev,
  // dG_j = g − g_prev); partial dots dF_kᵀ dF_j (k in use) and dF_kᵀ f;
  // f_prev ← f, g_prev ← g.
  const int cols = used_after;
  const std::size_t stride = 2 * static_cast<std::size_t>(m_);
  partial_.assign(num_blocks * stride, 0.0);
  parallel_blocks(threads_, num_blocks, [&](std::size_t b) {
    const Eigen::Index lo = static_cast<Eigen::Index>(b) * kBlock;
    const Eigen::Index hi = std::min(n_, lo + kBlock);
    double* dots = partial_.data() + b * stride;  // [0, m): with dF_j; [m, 2m): with f
    for (Eigen::Index i = lo; i < hi; ++i) {
      const double f = g[i] - x[i];
      if (add) {
        const double df = f - f_prev_[i];
        dF_(i, j) = df;
        dG_(i, j) = g[i] - g_prev_[i];
      }
      for (int k = 0; k < cols; ++k) {
        const double dfk = dF_(i, k);
        if (add) dots[k] += dfk * dF_(i, j);
        dots[m_ + k] += dfk * f;
      }
      f_prev_[i] = f;
      g_prev_[i] = g[i];
    }
  });
  has_previous_ = true;
  if (add) {
    used_ = used_after;
    next_ = (next_ + 1) % m_;
  }
  if (used_ == 0) {
    out_ = g;
    return out_;
  }
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(used_);
  Eigen::VectorXd gram_row = Eigen::VectorXd::Zero(used_);
  for (std::size_t b = 0; b < num_blocks; ++b) {
    const double* dots = partial_.data() + b * stride;
    for (int k = 0; k < used_; ++k) {
      gram_row[k] += dots[k];
      rhs[k] += dots[m_ + k];
    }
  }
  if (add) {
    for (int k = 0; k < used_; ++k) {
      gram_(j, k) = gram_row[k];
      gram_(k, j) = gram_row[k];
    }
  }
  // Scaled normal equations: S ΔFᵀΔF S y = S ΔFᵀ f, θ = S y.
  Eigen::VectorXd scale(used_);
  for (int k = 0; k < used_; ++k) {
    const double d = gram_(k, k);
    scale[k] = d > 0.0 ? 1.0 / std::sqrt(d) : 0.0;
  }
  Eigen::MatrixXd A = scale.asDiagonal() * gram_.topLeftCorner(used_, used_) * scale.asDiagonal();
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod;
  cod.setThreshold(1e-10);
  cod.compute(A);
  Eigen::VectorXd theta = scale.asDiagonal() * cod.solve((scale.asDiagonal() * rhs).eval());
  if (!theta.allFinite()) theta.setZero();
  // Pass 2: out = g − ΔG θ.
  parallel_blocks(threads_, num_blocks, [&](std::size_t b) {
    const Eigen::Index lo = static_cast<Eigen::Index>(b) * kBlock;
    const Eigen::Index hi = std::min(n_, lo + kBlock);
    for (Eigen::Index i = lo; i < hi; ++i) {
      double v = g[i];
      for (int k = 0; k < used_; ++k) v -= dG_(i, k) * theta[k];
      out_[i] = v;
    }
  });
  return out_;
}

}  // namespace blend::solvers
