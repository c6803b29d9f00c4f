// The initial maps of ArapParameterizer: Tutte, harmonic and LSCM
// (boundary on a circle or two pins) and the projection onto the best-fit
// plane, with their fallbacks (detail_arap_param.h).
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "solvers/deform/detail_arap_param.h"
#include "solvers/linear/quadratic.h"

namespace blend::solvers {


MatX2 ArapParameterizer::Impl::circle_boundary() const {
  const std::size_t nbv = boundary.size();
  double L = 0.0;
  for (double l : boundary_len) L += l;
  const double R = L / (2.0 * std::numbers::pi);
  MatX2 Y(static_cast<Eigen::Index>(nbv), 2);
  double s = 0.0;
  for (std::size_t k = 0; k < nbv; ++k) {
    const double th = 2.0 * std::numbers::pi * s / L;
    Y(static_cast<Eigen::Index>(k), 0) = R * std::cos(th);
    Y(static_cast<Eigen::Index>(k), 1) = R * std::sin(th);
    s += boundary_len[k];
  }
  return Y;
}

MatX2 ArapParameterizer::Impl::fixed_boundary_map(const SpMat& Q) const {
  FixedQuadratic fq;
  fq.precompute(Q, boundary, opt.backend, opt.solver_options);
  const Eigen::MatrixXd Y = circle_boundary();
  return fq.solve(Y);
}

MatX2 ArapParameterizer::Impl::tutte() const {
  const SpMat& K = stiffness();
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(K.nonZeros()));
  std::vector<double> deg(static_cast<std::size_t>(n), 0.0);
  for (Eigen::Index c = 0; c < K.outerSize(); ++c) {
    for (SpMat::InnerIterator it(K, c); it; ++it) {
      if (it.row() == it.col()) continue;
      trip.emplace_back(static_cast<int>(it.row()), static_cast<int>(it.col()), -1.0);
      deg[static_cast<std::size_t>(c)] += 1.0;
    }
  }
  for (Eigen::Index v = 0; v < n; ++v)
    trip.emplace_back(static_cast<int>(v), static_cast<int>(v), deg[v]);
  SpMat Q(n, n);
  Q.setFromTriplets(trip.begin(), trip.end());
  return fixed_boundary_map(Q);
}

MatX2 ArapParameterizer::Impl::lscm(bool* converged) const {
  // Pins: boundary vertex 0 and the boundary vertex farthest from it in
  // 3-D (distance d0) at (0, 0) and (d0, 0).
  const int p0 = boundary.front();
  int p1 = boundary.back();
  double d0 = -1.0;
  for (int v : boundary) {
    const double d = (V3.row(v) - V3.row(p0)).norm();
    if (d > d0) {
      d0 = d;
      p1 = v;
    }
  }
  const SpMat& K = stiffness();
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(2 * K.nonZeros() + 4 * boundary.size()));
  for (Eigen::Index c = 0; c < K.outerSize(); ++c) {
    for (SpMat::InnerIterator it(K, c); it; ++it) {
      trip.emplace_back(static_cast<int>(it.row()), static_cast<int>(it.col()), it.value());
      trip.emplace_back(static_cast<int>(it.row() + n), static_cast<int>(it.col() + n),
                        it.value());
    }
  }
  // − area form: xᵀ A x = Σ_{loop edges i→j} (u_i v_j − u_j v_i).
  const int nn = static_cast<int>(n);
  for (std::size_t k = 0; k < boundary.size(); ++k) {
    const int i = boundary[k], j = boundary[(k + 1) % boundary.size()];
    trip.emplace_back(i, nn + j, -0.5);
    trip.emplace_back(nn + j, i, -0.5);
    trip.emplace_back(j, nn + i, 0.5);
    trip.emplace_back(nn + i, j, 0.5);
  }
  SpMat Q(2 * n, 2 * n);
  Q.setFromTriplets(trip.begin(), trip.end());
  FixedQuadratic fq;
  fq.precompute(Q, {p0, p1, nn + p0, nn + p1}, opt.backend, opt.solver_options);
  Eigen::MatrixXd Y(4, 1);
  Y << 0.0, d0, 0.0, 0.0;
  const Eigen::MatrixXd x = fq.solve(Y);
  if (converged) *converged = fq.last_report().converged;
  MatX2 uv(n, 2);
  uv.col(0) = x.topRows(n);
  uv.col(1) = x.bottomRows(n);
  return uv;
}

MatX2 ArapParameterizer::Impl::plane_projection() const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero(), nsum = Eigen::Vector3d::Zero();
  double wsum = 0.0;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (Eigen::Index t = 0; t < m; ++t) {
    const Eigen::Vector3d a = V3.row(F(t, 0)).transpose(), b = V3.row(F(t, 1)).transpose(),
                          d = V3.row(F(t, 2)).transpose();
    const Eigen::Vector3d nt = (b - a).cross(d - a);  // 2 A n
    const double w = 0.5 * nt.norm();
    nsum += nt;
    c += w * (a + b + d) / 3.0;
    wsum += w;
  }
  c /= wsum;
  // Second moment of each triangle (exact for a uniform density):
  // A/12 (Σ pᵢpᵢᵀ + (Σ pᵢ)(Σ pᵢ)ᵀ), centred at c.
  for (Eigen::Index t = 0; t < m; ++t) {
    const Eigen::Vector3d a = V3.row(F(t, 0)).transpose() - c,
                          b = V3.row(F(t, 1)).transpose() - c,
                          d = V3.row(F(t, 2)).transpose() - c;
    const double w = 0.5 * (b - a).cross(d - a).norm();
    const Eigen::Vector3d sum = a + b + d;
    S += (w / 12.0) * (a * a.transpose() + b * b.transpose() + d * d.transpose() +
                       sum * sum.transpose());
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  Eigen::Vector3d N = es.eigenvectors().col(0);  // smallest spread
  if (N.dot(nsum) < 0.0) N = -N;
  Eigen::Vector3d e1 = es.eigenvectors().col(2);  // largest spread
  e1 = (e1 - e1.dot(N) * N).normalized();
  const Eigen::Vector3d e2 = N.cross(e1);  // (e1, e2, N) right-handed
  MatX2 uv(n, 2);
  for (Eigen::Index v = 0; v < n; ++v) {
    const Eigen::Vector3d p = V3.row(v).transpose() - c;
    uv(v, 0) = p.dot(e1);
    uv(v, 1) = p.dot(e2);
  }
  return uv;
}

ArapParameterizer::Impl::InitialMap ArapParameterizer::Impl::initial_map() const {
  const Timer t0;
  InitialMap r;
  const ArapInit want = opt.init;
  bool solved = true;
  switch (want) {
    case ArapInit::tutte: r.uv = tutte(); break;
    case ArapInit::harmonic: r.uv = fixed_boundary_map(stiffness()); break;
    case ArapInit::lscm: r.uv = lscm(&solved); break;
    case ArapInit::plane: r.uv = plane_projection(); break;
  }
  r.flipped = count_flipped(r.uv);
  r.used = want;
  int flipped_now = r.flipped;
  if (want == ArapInit::plane && flipped_now > 0) {
    r.uv = lscm(&solved);
    r.used = ArapInit::lscm;
    flipped_now = count_flipped(r.uv);
  }
  // A flipped start, or an LSCM solve that an iterative backend did not
  // converge (its coupled u–v system is not Laplacian-like): Tutte, whose
  // system is a plain Laplacian.
  if (r.used != ArapInit::tutte && (flipped_now > 0 || !solved)) {
    r.uv = tutte();
    r.used = ArapInit::tutte;
  }
  r.seconds = t0.seconds();
  return r;
}

}  // namespace blend::solvers
