// The multigrid cycle (V, W, K) and its kernels: Chebyshev smoothing,
// residuals, restriction and prolongation, row-parallel on the shared pool
// (solvers/common/parallel.h). Every row is computed by one thread with the
// same arithmetic whatever the partition, and dot products are serial, so
// results are bit-identical for any thread count.
#include <cmath>

#include "solvers/multigrid/detail_solver.h"

namespace blend::solvers {

namespace {

using Index = mg_detail::Index;

/// Y = S X for a sparse matrix S stored by rows (CSR arrays `outer`,
/// `inner`, `val`), k columns, rows [s, e); Y += S X when accumulate,
/// Y = B − S X when bp (B) is given.
template <int K>
void spmm_rows(Index s, Index e, const int* outer, const int* inner, const double* val,
               const double* xp, double* yp, const double* bp, bool accumulate, int k) {
  const int kk = K > 0 ? K : k;
  for (Index i = s; i < e; ++i) {
    double acc[mg_detail::kMaxBlock] = {0.0, 0.0, 0.0, 0.0};
    for (int p = outer[i]; p < outer[i + 1]; ++p) {
      const double v = val[p];
      const double* xr = xp + static_cast<Index>(inner[p]) * kk;
      for (int c = 0; c < kk; ++c) acc[c] += v * xr[c];
    }
    double* yr = yp + i * kk;
    if (bp) {
      const double* br = bp + i * kk;
      for (int c = 0; c < kk; ++c) yr[c] = br[c] - acc[c];
    } else if (accumulate) {
      for (int c = 0; c < kk; ++c) yr[c] += acc[c];
    } else {
      for (int c = 0; c < kk; ++c) yr[c] = acc[c];
    }
  }
}

void spmm(Index s, Index e, const int* outer, const int* inner, const double* val,
          const double* xp, double* yp, const double* bp, bool accumulate, int k) {
  switch (k) {  // fixed widths unroll the column loop
    case 1: spmm_rows<1>(s, e, outer, inner, val, xp, yp, bp, accumulate, k); break;
    case 3: spmm_rows<3>(s, e, outer, inner, val, xp, yp, bp, accumulate, k); break;
    default: spmm_rows<0>(s, e, outer, inner, val, xp, yp, bp, accumulate, k); break;
  }
}

}  // namespace

MultigridSolver::Impl::Block MultigridSolver::Impl::zero_block(Index n, Index k) {
  Block B(n, k);
  mg_detail::advise_huge_pages(B.data(), static_cast<std::size_t>(B.size()) * sizeof(double));
  B.setZero();
  return B;
}

void MultigridSolver::Impl::set_width(int k) {
  for (std::size_t l = 0; l < levels.size(); ++l) {
    Level& L = levels[l];
    const Index n = L.A.rows();
    const bool krylov = cycle_kind == MultigridCycle::K && l > 0 && l + 1 < levels.size();
    auto size = [&](Block& B) {
      if (B.rows() != n || B.cols() != k) B = zero_block(n, k);
    };
    for (Block* B : {&L.x, &L.b, &L.r, &L.d, &L.xn}) size(*B);
    for (Block* B : {&L.kb, &L.kc, &L.kv, &L.kw}) {
      if (krylov) size(*B);
      else *B = Block();
    }
  }
}

// A is symmetric: its CSC arrays are its rows.
void MultigridSolver::Impl::residual(Level& L, const Block& X, const Block& B, Block& R) {
  const int k = static_cast<int>(X.cols());
  parallel_ranges(L.threads, L.A.rows(), 2, [&](Index s, Index e) {
    spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), X.data(), R.data(),
         B.data(), false, k);
  });
}

void MultigridSolver::Impl::subtract_finest_product(const double* xp, Index stride,
                                                    Eigen::VectorXd& r) {
  const Level& F = levels.front();
  const int* outer = F.A.outerIndexPtr();
  const int* inner = F.A.innerIndexPtr();
  const double* val = F.A.valuePtr();
  parallel_ranges(F.threads, F.A.rows(), 2,
                  [&](Index s, Index e) {  // A symmetric: CSC columns are rows
                    for (Index i = s; i < e; ++i) {
                      double acc = 0.0;
                      for (int p = outer[i]; p < outer[i + 1]; ++p)
                        acc += val[p] * xp[inner[p] * stride];
                      r[i] -= acc;
                    }
                  });
}

void MultigridSolver::Impl::apply(Level& L, const Block& X, Block& Y) {
  const int k = static_cast<int>(X.cols());
  parallel_ranges(L.threads, L.A.rows(), 2, [&](Index s, Index e) {
    spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), X.data(), Y.data(),
         nullptr, false, k);
  });
}

void MultigridSolver::Impl::smooth(Level& L, bool zero_initial) {
  const double lmax = L.lmax;
  const double lmin = lmax / chebyshev_ratio;
  const double theta = 0.5 * (lmax + lmin);
  const double delta = 0.5 * (lmax - lmin);
  const double sigma = theta / delta;
  double rho = 1.0 / sigma;
  const int k = static_cast<int>(L.x.cols());
  const double* dinv = L.inv_diag.data();
  for (int step = 0; step < smoothing_steps; ++step) {
    double c1 = 0.0, c2 = 1.0 / theta;
    if (step > 0) {
      const double rho_new = 1.0 / (2.0 * sigma - rho);
      c1 = rho_new * rho;
      c2 = 2.0 * rho_new / delta;
      rho = rho_new;
    }
    const double* bp = L.b.data();
    const double* xp = L.x.data();
    double* dp = L.d.data();
    double* xn = L.xn.data();
    double* rp = L.r.data();
    if (step == 0 && zero_initial) {
      parallel_ranges(L.threads, L.A.rows(), 2, [&](Index s, Index e) {
        for (Index i = s; i < e; ++i)
          for (int c = 0; c < k; ++c) {
            const Index q = i * k + c;
            dp[q] = c2 * dinv[i] * bp[q];
            xn[q] = dp[q];
          }
      });
    } else {
      parallel_ranges(L.threads, L.A.rows(), 2, [&](Index s, Index e) {
        // r = b − A x for this chunk's rows, then the Chebyshev update.
        spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), xp, rp, bp, false,
             k);
        for (Index i = s; i < e; ++i)
          for (int c = 0; c < k; ++c) {
            const Index q = i * k + c;
            dp[q] = c1 * dp[q] + c2 * dinv[i] * rp[q];
            xn[q] = xp[q] + dp[q];
          }
      });
    }
    L.x.swap(L.xn);
  }
}

void MultigridSolver::Impl::cycle(std::size_t l, bool zero_initial) {
  Level& L = levels[l];
  if (l + 1 == levels.size()) {
    const Eigen::MatrixXd rhs = L.b;  // the coarse factor solves column-major blocks
    L.x = coarse.solve(rhs);
    return;
  }
  smooth(L, zero_initial);
  residual(L, L.x, L.b, L.r);
  restrict_residual(L, levels[l + 1]);
  coarse_correction(l + 1);
  prolongate_correction(L, levels[l + 1]);
  smooth(L, false);
}

void MultigridSolver::Impl::restrict_residual(Level& L, Level& C) {
  const int k = static_cast<int>(L.x.cols());
  if (L.implicit) {
    // C.b = Pᵀ R = Tᵀ (R − A (ω D⁻¹ R)).
    const double* rp = L.r.data();
    double* dp = L.d.data();
    const double w = L.omega;
    parallel_ranges(L.threads, L.A.rows(), 2, [&](Index s, Index e) {
      for (Index i = s; i < e; ++i)
        for (int c = 0; c < k; ++c) dp[i * k + c] = w * L.inv_diag[i] * rp[i * k + c];
    });
    parallel_ranges(L.threads, L.A.rows(), 2, [&](Index s, Index e) {
      spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), L.d.data(),
           L.xn.data(), L.r.data(), false, k);
    });
    parallel_ranges(L.threads, L.T.cols(), 2, [&](Index s, Index e) {
      spmm(s, e, L.T.outerIndexPtr(), L.T.innerIndexPtr(), L.T.valuePtr(), L.xn.data(),
           C.b.data(), nullptr, false, k);
    });
  } else {
    // C.b = Pᵀ R (P's CSC columns are the rows of Pᵀ).
    parallel_ranges(L.threads, L.P.cols(), 2, [&](Index s, Index e) {
      spmm(s, e, L.P.outerIndexPtr(), L.P.innerIndexPtr(), L.P.valuePtr(), L.r.data(),
           C.b.data(), nullptr, false, k);
    });
  }
}

void MultigridSolver::Impl::prolongate_correction(Level& L, const Level& C) {
  const int k = static_cast<int>(L.x.cols());
  if (L.implicit) {
    // X += P X_c = E − ω D⁻¹ A E with E = T X_c.
    parallel_ranges(L.threads, L.Tr.rows(), 2, [&](Index s, Index e) {
      spmm(s, e, L.Tr.outerIndexPtr(), L.Tr.innerIndexPtr(), L.Tr.valuePtr(), C.x.data(),
           L.d.data(), nullptr, false, k);
    });
    const double* ep = L.d.data();
    double* ap = L.xn.data();
    double* xp = L.x.data();
    const double w = L.omega;
    parallel_ranges(L.threads, L.A.rows(), 2, [&](Index s, Index e) {
      spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), ep, ap, nullptr,
           false, k);
      for (Index i = s; i < e; ++i)
        for (int c = 0; c < k; ++c) {
          const Index q = i * k + c;
          xp[q] += ep[q] - w * L.inv_diag[i] * ap[q];
        }
    });
  } else {
    // X += P X_c.
    parallel_ranges(L.threads, L.Pr.rows(), 2, [&](Index s, Index e) {
      spmm(s, e, L.Pr.outerIndexPtr(), L.Pr.innerIndexPtr(), L.Pr.valuePtr(), C.x.data(),
           L.x.data(), nullptr, true, k);
    });
  }
}

/// Approximate solve of A_c X = B on level c (B in C.b, X into C.x):
/// one cycle (V), two (W), or for the K-cycle two steps of a Krylov
/// method preconditioned by the cycle (Notay & Vassilevski 2008): with
/// c₁ = cycle(b), v = A c₁, ρ₁ = c₁ᵀv, α₁ = c₁ᵀb and r̃ = b − (α₁/ρ₁) v, stop
/// at X = (α₁/ρ₁) c₁ when every column has ‖r̃‖ ≤ 0.25 ‖b‖; else with
/// d = cycle(r̃), w = A d, γ = dᵀv, β = dᵀw, α₂ = dᵀr̃, ρ₂ = β − γ²/ρ₁:
/// X = (α₁/ρ₁ − γα₂/(ρ₁ρ₂)) c₁ + (α₂/ρ₂) d, the A-norm minimiser over
/// span{c₁, d}. The coarsest level is solved exactly (one visit).
void MultigridSolver::Impl::coarse_correction(std::size_t c) {
  Level& C = levels[c];
  const bool inner = c + 1 < levels.size();
  if (cycle_kind != MultigridCycle::K || !inner) {
    C.x.setZero();
    cycle(c, true);
    if (cycle_kind == MultigridCycle::W && inner) cycle(c, false);
    return;
  }
  const int k = static_cast<int>(C.x.cols());
  const Index n = C.A.rows();
  C.kb = C.b;
  C.x.setZero();
  cycle(c, true);
  C.kc = C.x;
  apply(C, C.kc, C.kv);
  double rho1[kMaxBlock], alpha1[kMaxBlock], bb[kMaxBlock], tt[kMaxBlock], a1[kMaxBlock];
  column_dots(C.kc, C.kv, rho1);
  column_dots(C.kc, C.kb, alpha1);
  column_dots(C.kb, C.kb, bb);
  for (int j = 0; j < k; ++j) a1[j] = rho1[j] > 0.0 ? alpha1[j] / rho1[j] : 0.0;
  for (Index i = 0; i < n; ++i)
    for (int j = 0; j < k; ++j) C.b(i, j) = C.kb(i, j) - a1[j] * C.kv(i, j);
  column_dots(C.b, C.b, tt);
  bool again = false;
  for (int j = 0; j < k; ++j)
    if (rho1[j] > 0.0 && tt[j] > 0.0625 * bb[j]) again = true;
  if (!again) {
    for (Index i = 0; i < n; ++i)
      for (int j = 0; j < k; ++j) C.x(i, j) = a1[j] * C.kc(i, j);
    return;
  }
  C.x.setZero();
  cycle(c, true);  // d, from r̃ in C.b
  apply(C, C.x, C.kw);
  double gamma[kMaxBlock], beta[kMaxBlock], alpha2[kMaxBlock], cc[kMaxBlock], cd[kMaxBlock];
  column_dots(C.x, C.kv, gamma);
  column_dots(C.x, C.kw, beta);
  column_dots(C.x, C.b, alpha2);
  for (int j = 0; j < k; ++j) {
    cc[j] = a1[j];
    cd[j] = 0.0;
    if (!(rho1[j] > 0.0)) continue;
    const double rho2 = beta[j] - gamma[j] * gamma[j] / rho1[j];
    if (rho2 > 1e-14 * beta[j] && std::isfinite(rho2)) {
      cc[j] = a1[j] - gamma[j] * alpha2[j] / (rho1[j] * rho2);
      cd[j] = alpha2[j] / rho2;
    }
  }
  for (Index i = 0; i < n; ++i)
    for (int j = 0; j < k; ++j) C.x(i, j) = cc[j] * C.kc(i, j) + cd[j] * C.x(i, j);
}

void MultigridSolver::Impl::column_dots(const Block& A, const Block& B, double* out) {
  const Index k = A.cols();
  for (Index c = 0; c < k; ++c) out[c] = 0.0;
  const double* a = A.data();
  const double* b = B.data();
  for (Index i = 0; i < A.rows(); ++i)
    for (Index c = 0; c < k; ++c) out[c] += a[i * k + c] * b[i * k + c];
}

}  // namespace blend::solvers
