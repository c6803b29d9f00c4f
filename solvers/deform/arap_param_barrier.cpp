// The steps of ArapParameterizer's ARAP + barrier iteration
// (ParamEnergy::arap_barrier): the local step (rotations, barrier
// derivative folded into the right-hand side matrices M_t, objective) and
// the global step (the prefactored ARAP system solved with that right-hand
// side: the gradient of the objective preconditioned by the ARAP matrix),
// in fixed blocks on the shared pool (detail_arap_param.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "solvers/common/parallel.h"
#include "solvers/deform/detail_arap_param.h"

namespace blend::solvers {

namespace {

using arap_param_detail::kBlock;

/// IPC's clamped log barrier ψ(x) = −(x − δ)² ln(x/δ) on (0, δ), 0 above;
/// C¹ at δ. Returns ψ and sets dpsi = ψ'(x).
inline double barrier_of(double x, double delta, double& dpsi) {
  if (x >= delta) {
    dpsi = 0.0;
    return 0.0;
  }
  const double r = x - delta, l = std::log(x / delta);
  dpsi = -2.0 * r * l - r * r / x;
  return -r * r * l;
}

}  // namespace

double ArapParameterizer::Impl::local_step_barrier(const MatX2& uv, int& newly_bad,
                                                   double* arap) {
  const int nb = tri_blocks();
  const double mu = opt.barrier_weight, delta = opt.barrier_area;
  // block_step holds the ARAP part of each block here (the line-search bound
  // does not run concurrently with a local step).
  parallel_blocks(threads, static_cast<std::size_t>(nb), [&](std::size_t bs) {
    const int b = static_cast<int>(bs);
    const Eigen::Index t0 = static_cast<Eigen::Index>(b) * kBlock;
    const Eigen::Index t1 = std::min<Eigen::Index>(m, t0 + kBlock);
    double e = 0.0, ea = 0.0;
    int bad = 0;
    for (Eigen::Index t = t0; t < t1; ++t) {
      const auto f = fit_triangle(uv, t);
      const double a = f.a, bb = f.bb, c = f.c, d = f.d, cs = f.cs, sn = f.sn;
      const char pos = f.positive;
      rot[2 * t] = cs;
      rot[2 * t + 1] = sn;
      const double arap_t = f.arap;
      ea += arap_t;
      const double det = a * d - bb * c;
      double* M = &bmat[4 * t];
      if (!pos || !(det > 0.0)) {
        if (positive[t]) ++bad;
        positive_new[t] = 0;
        e = std::numeric_limits<double>::infinity();
        M[0] = cs;
        M[1] = -sn;
        M[2] = sn;
        M[3] = cs;
        continue;
      }
      positive_new[t] = 1;
      double dpsi;
      const double psi = barrier_of(det, delta, dpsi);
      e += arap_t + mu * area[t] * psi;
      // ∂det/∂J = cof(J) = [[d, −c], [−b, a]].
      const double h = 0.5 * mu * dpsi;
      M[0] = cs - h * d;
      M[1] = -sn + h * c;
      M[2] = sn + h * bb;
      M[3] = cs - h * a;
    }
    block_energy[b] = e;
    block_step[b] = ea;
    block_bad[b] = bad;
  });
  double e = 0.0, ea = 0.0;
  newly_bad = 0;
  for (int b = 0; b < nb; ++b) {
    e += block_energy[b];
    ea += block_step[b];
    newly_bad += block_bad[b];
  }
  if (arap) *arap = ea / total_area;
  return e / total_area;
}

double ArapParameterizer::Impl::global_step_barrier(const MatX2& uv, SolveReport& rep) {
  const int nb = vtx_blocks();
  parallel_blocks(threads, static_cast<std::size_t>(nb), [&](std::size_t bs) {
    const int b = static_cast<int>(bs);
    const Eigen::Index v0 = std::max<Eigen::Index>(1, static_cast<Eigen::Index>(b) * kBlock);
    const Eigen::Index v1 = std::min<Eigen::Index>(n, static_cast<Eigen::Index>(b + 1) * kBlock);
    for (Eigen::Index v = v0; v < v1; ++v) {
      double bx = 0.0, by = 0.0;
      for (int p = inc_ptr[v]; p < inc_ptr[v + 1]; ++p) {
        const double* M = &bmat[4 * inc_tri[p]];
        const double wx = incw[2 * p], wy = incw[2 * p + 1];
        bx += M[0] * wx + M[1] * wy;
        by += M[2] * wx + M[3] * wy;
      }
      rhs(v - 1, 0) = bx;
      rhs(v - 1, 1) = by;
    }
  });
  solve_pinned(uv, rep);
  // dᵀ K d over fixed vertex blocks (d_0 = 0), reduced in block order.
  std::vector<double> part(static_cast<std::size_t>(nb), 0.0);
  parallel_blocks(threads, static_cast<std::size_t>(nb), [&](std::size_t bs) {
    const int b = static_cast<int>(bs);
    const Eigen::Index v0 = static_cast<Eigen::Index>(b) * kBlock;
    const Eigen::Index v1 = std::min<Eigen::Index>(n, static_cast<Eigen::Index>(b + 1) * kBlock);
    double s = 0.0;
    for (Eigen::Index v = v0; v < v1; ++v) {
      const double dx = u_glob(v, 0) - uv(v, 0), dy = u_glob(v, 1) - uv(v, 1);
      double kx = 0.0, ky = 0.0;
      for (SpMat::InnerIterator it(K, v); it; ++it) {
        const Eigen::Index w = it.row();
        kx += it.value() * (u_glob(w, 0) - uv(w, 0));
        ky += it.value() * (u_glob(w, 1) - uv(w, 1));
      }
      s += dx * kx + dy * ky;
    }
    part[b] = s;
  });
  double dkd = 0.0;
  for (int b = 0; b < nb; ++b) dkd += part[b];
  return -2.0 * dkd / total_area;
}

double ArapParameterizer::Impl::arap_energy(const MatX2& uv) const {
  double e = 0.0;
  for (Eigen::Index t = 0; t < m; ++t) e += fit_triangle(uv, t).arap;
  return e / total_area;
}

}  // namespace blend::solvers
