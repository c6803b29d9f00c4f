// The outer iterations of MultigridSolver: stand-alone cycles ("multigrid")
// and (flexible) conjugate gradients preconditioned by one cycle
// ("mg-pcg"), on blocks of up to four right-hand sides, plus the residuals
// the frame reports (multigrid.h).
#include <algorithm>
#include <cmath>

#include "solvers/multigrid/detail_solver.h"

namespace blend::solvers {

using mg_detail::Index;

Eigen::MatrixXd MultigridSolver::own_residual(const Eigen::MatrixXd& B,
                                              const Eigen::MatrixXd& X) const {
  Impl& im = *impl_;
  const Index n_mg = im.mg_rows();
  Eigen::MatrixXd R(B.rows(), B.cols());
  Eigen::VectorXd x(n_mg), r(n_mg), xd(im.n_direct), rd(im.n_direct);
  for (Index c = 0; c < B.cols(); ++c) {  // one column at a time: O(n) extra memory
    // In the solver's numbering: r = P b − A (P x), returned as Pᵀ r.
    im.gather(B.col(c), &r, &rd);
    im.gather(X.col(c), &x, &xd);
    if (n_mg > 0) im.subtract_finest_product(x.data(), 1, r);
    if (im.n_direct > 0) rd.noalias() -= im.direct_A.selfadjointView<Eigen::Lower>() * xd;
    im.scatter(r.data(), 1, rd.data(), R.col(c));
  }
  return R;
}

Eigen::MatrixXd MultigridSolver::solve_factored(const Eigen::MatrixXd& B) {
  Impl& im = *impl_;
  using Block = Impl::Block;
  const LinearSolverOptions& o = options();
  const int max_it = o.max_iterations > 0 ? o.max_iterations : mg_.default_max_iterations;
  const double tol = o.tolerance;
  const Index n = im.mg_rows();
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(B.rows(), B.cols());
  history_.assign(static_cast<std::size_t>(B.cols()), {});
  report_.converged = true;
  report_.iterations = 0;
  if (im.n_direct > 0) {
    // The directly factored components: one CHOLMOD solve of their rows
    // (the trailing unknowns of the solver's numbering).
    Eigen::MatrixXd Bd(im.n_direct, B.cols());
    Eigen::VectorXd d;
    for (Index c = 0; c < B.cols(); ++c) {
      im.gather(B.col(c), nullptr, &d);
      Bd.col(c) = d;
    }
    const Eigen::MatrixXd Xd = im.direct->solve(Bd);
    for (Index c = 0; c < B.cols(); ++c) im.scatter(nullptr, 0, Xd.col(c).data(), X.col(c));
    report_.converged = im.direct->last_report().converged;
    report_.iterations = 1;
  }
  if (n == 0) return X;
  Impl::Level& F = im.levels.front();
  // The multigrid part, solved in the breadth-first numbering (its first n
  // unknowns), returned in the caller's.
  auto column_of_B = [&](Index c) {
    Eigen::VectorXd v;
    im.gather(B.col(c), &v, nullptr);
    return v;
  };
  // Columns with a zero right-hand side are exact at x = 0; the others are
  // solved in blocks of up to kMaxBlock columns, each column with its own
  // iteration (scalars, stopping) but sharing every pass over the matrices.
  std::vector<Index> todo;
  for (Index c = 0; c < B.cols(); ++c)
    if (column_of_B(c).norm() != 0.0) todo.push_back(c);
  for (std::size_t first = 0; first < todo.size(); first += Impl::kMaxBlock) {
    const int k = static_cast<int>(std::min<std::size_t>(Impl::kMaxBlock, todo.size() - first));
    im.set_width(k);
    Block b = Impl::zero_block(n, k);
    for (int c = 0; c < k; ++c) b.col(c) = column_of_B(todo[first + c]);
    double bn[Impl::kMaxBlock], rr[Impl::kMaxBlock];
    Impl::column_dots(b, b, bn);
    for (int c = 0; c < k; ++c) bn[c] = std::sqrt(bn[c]);
    bool active[Impl::kMaxBlock], ok[Impl::kMaxBlock];
    int its[Impl::kMaxBlock];
    for (int c = 0; c < k; ++c) {
      active[c] = true;
      ok[c] = false;
      its[c] = 0;
    }
    auto hist = [&](int c) -> std::vector<double>& {
      return history_[static_cast<std::size_t>(todo[first + c])];
    };
    auto store = [&](int c, const Block& x) {
      im.scatter(x.data() + c, k, nullptr, X.col(todo[first + c]));
    };
    auto any_active = [&] {
      for (int c = 0; c < k; ++c)
        if (active[c]) return true;
      return false;
    };
    if (!mg_.pcg) {
      Block r(n, k);
      F.b = b;
      F.x.setZero();
      for (int it = 0; it < max_it && any_active(); ++it) {
        im.cycle(0, it == 0);
        im.residual(F, F.x, F.b, r);
        Impl::column_dots(r, r, rr);
        for (int c = 0; c < k; ++c) {
          if (!active[c]) continue;
          const double rel = std::sqrt(rr[c]) / bn[c];
          its[c] = it + 1;
          hist(c).push_back(rel);
          if (!std::isfinite(rel) || rel > 1e6) {  // diverging: report
            active[c] = false;
            store(c, F.x);
          } else if (rel <= tol) {
            active[c] = false;
            ok[c] = true;
            store(c, F.x);
          }
        }
      }
      for (int c = 0; c < k; ++c)
        if (active[c]) store(c, F.x);
    } else {
      // The K-cycle is not a fixed linear operator: flexible CG (Notay
      // 2000), β = zᵀ(r − r_prev) / z_prevᵀ r_prev, keeps the iteration a
      // conjugate-direction method with it; for a linear cycle it equals CG.
      // With r = r_prev − α q the numerator is −α zᵀq, so r_prev is not kept.
      // Memory: the residual r lives in the finest level's right-hand side
      // F.b and the preconditioned z in its iterate F.x (the cycle reads and
      // writes them there anyway); besides them only x, p and q are n × k.
      const bool flexible = mg_.cycle == MultigridCycle::K;
      F.b.swap(b);  // r = b lives in F.b; the true residual reads B itself
      Block().swap(b);
      Block x = Impl::zero_block(n, k), p = Impl::zero_block(n, k), q = Impl::zero_block(n, k);
      auto precondition = [&] {  // F.x = C F.b
        F.x.setZero();
        im.cycle(0, true);
      };
      precondition();
      p = F.x;
      double rz[Impl::kMaxBlock], pq[Impl::kMaxBlock], alpha[Impl::kMaxBlock];
      Impl::column_dots(F.b, F.x, rz);
      Eigen::VectorXd rt;
      for (int it = 0; it < max_it && any_active(); ++it) {
        im.apply(F, p, q);
        Impl::column_dots(p, q, pq);
        for (int c = 0; c < k; ++c) {
          alpha[c] = 0.0;
          if (!active[c]) continue;
          if (!(pq[c] > 0.0) || !std::isfinite(rz[c])) {  // not SPD (or preconditioner not)
            active[c] = false;
            continue;
          }
          alpha[c] = rz[c] / pq[c];
        }
        double* rp = F.b.data();
        for (Index i = 0; i < n; ++i)
          for (int c = 0; c < k; ++c) {
            x(i, c) += alpha[c] * p(i, c);
            rp[i * k + c] -= alpha[c] * q(i, c);
          }
        Impl::column_dots(F.b, F.b, rr);
        for (int c = 0; c < k; ++c) {
          if (!(active[c] && std::sqrt(rr[c]) / bn[c] <= tol)) continue;
          // Confirm with the true residual b − A x, one column at a time.
          rt = column_of_B(todo[first + c]);
          im.subtract_finest_product(x.data() + c, k, rt);
          rr[c] = rt.squaredNorm();
          for (Index i = 0; i < n; ++i) rp[i * k + c] = rt[i];
        }
        for (int c = 0; c < k; ++c) {
          if (!active[c]) continue;
          const double rel = std::sqrt(rr[c]) / bn[c];
          its[c] = it + 1;
          hist(c).push_back(rel);
          if (!std::isfinite(rel)) {
            active[c] = false;
          } else if (rel <= tol) {
            active[c] = false;
            ok[c] = true;
          }
        }
        if (!any_active()) break;
        precondition();
        double rz_new[Impl::kMaxBlock], beta[Impl::kMaxBlock], qz[Impl::kMaxBlock];
        Impl::column_dots(F.b, F.x, rz_new);
        if (flexible) Impl::column_dots(q, F.x, qz);
        for (int c = 0; c < k; ++c) {
          const double num = flexible ? -alpha[c] * qz[c] : rz_new[c];
          beta[c] = active[c] ? num / rz[c] : 0.0;
          if (active[c]) rz[c] = rz_new[c];
        }
        const double* zp = F.x.data();
        for (Index i = 0; i < n; ++i)
          for (int c = 0; c < k; ++c)
            if (active[c]) p(i, c) = zp[i * k + c] + beta[c] * p(i, c);
      }
      for (int c = 0; c < k; ++c) store(c, x);
    }
    for (int c = 0; c < k; ++c) {
      report_.converged = report_.converged && ok[c];
      report_.iterations = std::max(report_.iterations, its[c]);
    }
  }
  return X;
}

}  // namespace blend::solvers
