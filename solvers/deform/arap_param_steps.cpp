// The steps of ArapParameterizer's iteration: ARAP and symmetric-Dirichlet
// (SLIM) local and global steps and the flip-free step bound of the line
// search, each in fixed blocks on the shared pool (detail_arap_param.h).
#include <algorithm>
#include <cmath>
#include <limits>

#include "solvers/common/parallel.h"
#include "solvers/deform/detail_arap_param.h"

namespace blend::solvers {

namespace {

using arap_param_detail::closest_rotation;
using arap_param_detail::cross2;
using arap_param_detail::kBlock;

/// Smallest positive root of a0 + a1 τ + a2 τ² (a0 > 0), +inf if none.
inline double first_positive_root(double a0, double a1, double a2) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  if (a2 == 0.0) return a1 < 0.0 ? -a0 / a1 : inf;
  const double disc = a1 * a1 - 4.0 * a2 * a0;
  if (disc < 0.0) return inf;
  const double q = -0.5 * (a1 + (a1 >= 0.0 ? 1.0 : -1.0) * std::sqrt(disc));
  double best = inf;
  const double r1 = q / a2;
  if (r1 > 0.0) best = r1;
  if (q != 0.0) {
    const double r2 = a0 / q;
    if (r2 > 0.0 && r2 < best) best = r2;
  }
  return best;
}

}  // namespace

double ArapParameterizer::Impl::local_step_sd(const MatX2& uv, int& newly_bad) {
  const int nb = tri_blocks();
  parallel_blocks(threads, static_cast<std::size_t>(nb), [&](std::size_t bs) {
    const int b = static_cast<int>(bs);
    const Eigen::Index t0 = static_cast<Eigen::Index>(b) * kBlock;
    const Eigen::Index t1 = std::min<Eigen::Index>(m, t0 + kBlock);
    double e = 0.0;
    int bad = 0;
    for (Eigen::Index t = t0; t < t1; ++t) {
      double a, bb, c, d;
      const char pos = jacobian(uv, t, a, bb, c, d);
      positive_new[t] = pos;
      const double E = 0.5 * (a + d), Fh = 0.5 * (a - d), G = 0.5 * (c + bb),
                   Hh = 0.5 * (c - bb);
      const double Q = std::hypot(E, Hh), Rr = std::hypot(Fh, G);
      const double s1 = Q + Rr, s2 = Q - Rr;
      if (!pos || !(s2 > 0.0)) {
        if (positive[t]) ++bad;
        e = std::numeric_limits<double>::infinity();
        continue;
      }
      const double a1 = std::atan2(G, Fh), a2 = std::atan2(Hh, E);
      const double phi = 0.5 * (a2 + a1);
      const double cp = std::cos(phi), sp = std::sin(phi);
      const double w1 = (1.0 + s1) * (1.0 + s1 * s1) / (s1 * s1 * s1);
      const double w2 = (1.0 + s2) * (1.0 + s2 * s2) / (s2 * s2 * s2);
      const double S00 = w1 * cp * cp + w2 * sp * sp, S01 = (w1 - w2) * cp * sp,
                   S11 = w1 * sp * sp + w2 * cp * cp;
      double cr, sr;
      closest_rotation(a, bb, c, d, cr, sr);
      double* S = &wS[3 * t];
      S[0] = S00;
      S[1] = S01;
      S[2] = S11;
      double* M = &wM[4 * t];
      M[0] = S00 * cr + S01 * sr;
      M[1] = -S00 * sr + S01 * cr;
      M[2] = S01 * cr + S11 * sr;
      M[3] = -S01 * sr + S11 * cr;
      e += area[t] * (s1 * s1 + s2 * s2 + 1.0 / (s1 * s1) + 1.0 / (s2 * s2) - 4.0);
    }
    block_energy[b] = e;
    block_bad[b] = bad;
  });
  double e = 0.0;
  newly_bad = 0;
  for (int b = 0; b < nb; ++b) {
    e += block_energy[b];
    newly_bad += block_bad[b];
  }
  return e / total_area;
}

void ArapParameterizer::Impl::build_sd_pattern() {
  const Eigen::Index N = n - 1;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(36 * m));
  for (Eigen::Index t = 0; t < m; ++t)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const int va = F(t, a), vb = F(t, b);
        if (va == 0 || vb == 0) continue;
        for (int al = 0; al < 2; ++al)
          for (int be = 0; be < 2; ++be)
            trip.emplace_back(static_cast<int>(al * N + va - 1), static_cast<int>(be * N + vb - 1),
                              1.0);
      }
  H.resize(2 * N, 2 * N);
  H.setFromTriplets(trip.begin(), trip.end());
  H.makeCompressed();
  hpos.assign(static_cast<std::size_t>(36 * m), -1);
  const int* outer = H.outerIndexPtr();
  const int* inner = H.innerIndexPtr();
  for (Eigen::Index t = 0; t < m; ++t)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const int va = F(t, a), vb = F(t, b);
        if (va == 0 || vb == 0) continue;
        for (int al = 0; al < 2; ++al)
          for (int be = 0; be < 2; ++be) {
            const int row = static_cast<int>(al * N + va - 1),
                      col = static_cast<int>(be * N + vb - 1);
            const int* p = std::lower_bound(inner + outer[col], inner + outer[col + 1], row);
            hpos[36 * t + 12 * a + 4 * b + 2 * al + be] = static_cast<int>(p - inner);
          }
      }
  wS.assign(static_cast<std::size_t>(3 * m), 0.0);
  wM.assign(static_cast<std::size_t>(4 * m), 0.0);
  sd_rhs.resize(2 * N);
}

void ArapParameterizer::Impl::global_step_sd(const MatX2& uv, SolveReport& rep) {
  const Eigen::Index N = n - 1;
  double* val = H.valuePtr();
  std::fill(val, val + H.nonZeros(), 0.0);
  sd_rhs.setZero();
  const double px[2] = {uv(0, 0), uv(0, 1)};
  for (Eigen::Index t = 0; t < m; ++t) {
    const double* g = &grad[6 * t];
    const double* S = &wS[3 * t];
    const double Sm[2][2] = {{S[0], S[1]}, {S[1], S[2]}};
    for (int a = 0; a < 3; ++a) {
      const int va = F(t, a);
      if (va == 0) continue;
      for (int b = 0; b < 3; ++b) {
        const int vb = F(t, b);
        const double kab = area[t] * (g[2 * a] * g[2 * b] + g[2 * a + 1] * g[2 * b + 1]);
        for (int al = 0; al < 2; ++al)
          for (int be = 0; be < 2; ++be) {
            const double v = Sm[al][be] * kab;
            if (vb == 0) {
              sd_rhs[al * N + va - 1] -= v * px[be];
            } else {
              val[hpos[36 * t + 12 * a + 4 * b + 2 * al + be]] += v;
            }
          }
      }
    }
  }
  for (Eigen::Index v = 1; v < n; ++v) {
    double bx = 0.0, by = 0.0;
    for (int p = inc_ptr[v]; p < inc_ptr[v + 1]; ++p) {
      const double* M = &wM[4 * inc_tri[p]];
      const double wx = incw[2 * p], wy = incw[2 * p + 1];
      bx += M[0] * wx + M[1] * wy;
      by += M[2] * wx + M[3] * wy;
    }
    sd_rhs[v - 1] += bx;
    sd_rhs[N + v - 1] += by;
  }
  sd_solver->factor(H);
  const Eigen::MatrixXd X = sd_solver->solve(sd_rhs);
  rep = sd_solver->last_report();
  u_glob(0, 0) = px[0];
  u_glob(0, 1) = px[1];
  for (Eigen::Index v = 1; v < n; ++v) {
    u_glob(v, 0) = X(v - 1, 0);
    u_glob(v, 1) = X(N + v - 1, 0);
  }
}

double ArapParameterizer::Impl::local_step(const MatX2& uv, int& newly_bad) {
  const int nb = tri_blocks();
  parallel_blocks(threads, static_cast<std::size_t>(nb), [&](std::size_t bs) {
    const int b = static_cast<int>(bs);
    const Eigen::Index t0 = static_cast<Eigen::Index>(b) * kBlock;
    const Eigen::Index t1 = std::min<Eigen::Index>(m, t0 + kBlock);
    double e = 0.0;
    int bad = 0;
    for (Eigen::Index t = t0; t < t1; ++t) {
      const auto f = fit_triangle(uv, t);
      rot[2 * t] = f.cs;
      rot[2 * t + 1] = f.sn;
      e += f.arap;
      if (positive[t] && !f.positive) ++bad;
      positive_new[t] = f.positive;
    }
    block_energy[b] = e;
    block_bad[b] = bad;
  });
  double e = 0.0;
  newly_bad = 0;
  for (int b = 0; b < nb; ++b) {
    e += block_energy[b];
    newly_bad += block_bad[b];
  }
  return e / total_area;
}

void ArapParameterizer::Impl::solve_pinned(const MatX2& uv, SolveReport& rep) {
  const double px = uv(0, 0), py = uv(0, 1);
  for (const auto& [v, kv] : pin_col) {
    rhs(v - 1, 0) -= kv * px;
    rhs(v - 1, 1) -= kv * py;
  }
  const Eigen::MatrixXd X = solver->solve(rhs);
  rep = solver->last_report();
  u_glob(0, 0) = px;
  u_glob(0, 1) = py;
  for (Eigen::Index v = 1; v < n; ++v) {
    u_glob(v, 0) = X(v - 1, 0);
    u_glob(v, 1) = X(v - 1, 1);
  }
}

void ArapParameterizer::Impl::global_step(const MatX2& uv, SolveReport& rep) {
  const int nb = vtx_blocks();
  parallel_blocks(threads, static_cast<std::size_t>(nb), [&](std::size_t bs) {
    const int b = static_cast<int>(bs);
    const Eigen::Index v0 = std::max<Eigen::Index>(1, static_cast<Eigen::Index>(b) * kBlock);
    const Eigen::Index v1 = std::min<Eigen::Index>(n, static_cast<Eigen::Index>(b + 1) * kBlock);
    for (Eigen::Index v = v0; v < v1; ++v) {
      double bx = 0.0, by = 0.0;
      for (int p = inc_ptr[v]; p < inc_ptr[v + 1]; ++p) {
        const int t = inc_tri[p];
        const double cs = rot[2 * t], sn = rot[2 * t + 1];
        const double wx = incw[2 * p], wy = incw[2 * p + 1];
        bx += cs * wx - sn * wy;
        by += sn * wx + cs * wy;
      }
      rhs(v - 1, 0) = bx;
      rhs(v - 1, 1) = by;
    }
  });
  solve_pinned(uv, rep);
}

double ArapParameterizer::Impl::max_step() {
  const int nb = tri_blocks();
  parallel_blocks(threads, static_cast<std::size_t>(nb), [&](std::size_t bs) {
    const int b = static_cast<int>(bs);
    const Eigen::Index t0 = static_cast<Eigen::Index>(b) * kBlock;
    const Eigen::Index t1 = std::min<Eigen::Index>(m, t0 + kBlock);
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index t = t0; t < t1; ++t) {
      if (!positive[t]) continue;
      const int i = F(t, 0), j = F(t, 1), k = F(t, 2);
      const double px = u_prev(j, 0) - u_prev(i, 0), py = u_prev(j, 1) - u_prev(i, 1);
      const double rx = u_prev(k, 0) - u_prev(i, 0), ry = u_prev(k, 1) - u_prev(i, 1);
      const double qx = (u_glob(j, 0) - u_prev(j, 0)) - (u_glob(i, 0) - u_prev(i, 0));
      const double qy = (u_glob(j, 1) - u_prev(j, 1)) - (u_glob(i, 1) - u_prev(i, 1));
      const double sx = (u_glob(k, 0) - u_prev(k, 0)) - (u_glob(i, 0) - u_prev(i, 0));
      const double sy = (u_glob(k, 1) - u_prev(k, 1)) - (u_glob(i, 1) - u_prev(i, 1));
      const double a0 = cross2(px, py, rx, ry);
      const double a1 = cross2(px, py, sx, sy) + cross2(qx, qy, rx, ry);
      const double a2 = cross2(qx, qy, sx, sy);
      best = std::min(best, first_positive_root(a0, a1, a2));
    }
    block_step[b] = best;
  });
  double best = std::numeric_limits<double>::infinity();
  for (int b = 0; b < nb; ++b) best = std::min(best, block_step[b]);
  return best;
}

}  // namespace blend::solvers
