#include "libblend/analysis/metrics.h"

#include <algorithm>
#include <limits>
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <string>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/spatial.h"
#include "solvers/deform/arap.h"

namespace blend {

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (na == 0.0 || nb == 0.0) return 0.0;
  // atan2 of |a×b| and a·b: accurate near 0 and π.
  return std::atan2(a.cross(b).norm(), a.dot(b)) * kDeg;
}

Quantiles5 quantiles5(const std::vector<double>& v) {
  return {quantile(v, 0.0), quantile(v, 0.05), quantile(v, 0.5), quantile(v, 0.95),
          quantile(v, 1.0)};
}

// Local frame [t1 t2 n] (columns) at every vertex of `mesh`: n the vertex
// normal, t1 the first outgoing edge projected on the tangent plane.
std::vector<Eigen::Matrix3d> local_frames(const Mesh& mesh) {
  const MatX3 N = vertex_normals(mesh);
  const auto X = points(mesh);
  std::vector<Eigen::Matrix3d> frames(mesh.n_vertices(), Eigen::Matrix3d::Identity());
  for (auto vh : mesh.vertices()) {
    const int i = vh.idx();
    Eigen::Vector3d n = N.row(i).transpose();
    if (n.squaredNorm() == 0.0) continue;
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    const HH h = mesh.halfedge_handle(vh);
    if (h.is_valid()) t = (X.row(mesh.to_vertex_handle(h).idx()) - X.row(i)).transpose();
    t -= t.dot(n) * n;
    if (t.norm() <= 1e-12 * std::max(1.0, X.row(i).norm())) {
      // Any tangent: the axis least aligned with n.
      Eigen::Index k = 0;
      n.cwiseAbs().minCoeff(&k);
      t = Eigen::Vector3d::Unit(k) - n(k) * n;
    }
    t.normalize();
    frames[static_cast<size_t>(i)].col(0) = t;
    frames[static_cast<size_t>(i)].col(1) = n.cross(t);
    frames[static_cast<size_t>(i)].col(2) = n;
  }
  return frames;
}

// Kabsch-aligned RMS of B against the best rigid motion of A.
double kabsch_rms(const MatX3& A, const MatX3& B) {
  if (A.rows() == 0) return 0.0;
  const Eigen::RowVector3d ca = A.colwise().mean(), cb = B.colwise().mean();
  const MatX3 a = A.rowwise() - ca, b = B.rowwise() - cb;
  const Eigen::Matrix3d R = solvers::closest_rotation(b.transpose() * a);  // R a ≈ b
  const MatX3 ra = a * R.transpose();
  return std::sqrt((ra - b).rowwise().squaredNorm().mean());
}

void check_finite(const Mesh& m, const char* name) {
  if (!points(m).allFinite())
    throw InvalidInput(std::string("measure_distortion: ") + name + " has non-finite coordinates");
}

}  // namespace

DistortionMetrics measure_distortion(const Mesh& P, const Mesh& thin_plate, const Mesh& blended,
                                     const Mesh& fitted, const SegmentResult& segmentation,
                                     const Mesh* base, const DistortionOptions& options) {
  const auto n = static_cast<Eigen::Index>(thin_plate.n_vertices());
  for (const auto& [m, name] : {std::pair<const Mesh*, const char*>{&P, "patch"},
                                {&thin_plate, "thin-plate"},
                                {&blended, "blended patch"},
                                {&fitted, "fitted thin-plate"}}) {
    if (static_cast<Eigen::Index>(m->n_vertices()) != n || m->n_faces() != thin_plate.n_faces())
      throw InvalidInput(std::string("measure_distortion: the ") + name + " has " +
                         std::to_string(m->n_vertices()) + " vertices and " +
                         std::to_string(m->n_faces()) + " faces, the thin-plate " +
                         std::to_string(n) + " and " + std::to_string(thin_plate.n_faces()));
    check_finite(*m, name);
  }
  if (options.base_neighbours < 1)
    throw InvalidInput("measure_distortion: base_neighbours must be >= 1");
  for (const auto& c : segmentation.components)
    for (int v : c.vertices)
      if (v < 0 || v >= n)
        throw InvalidInput("measure_distortion: component vertex " + std::to_string(v) +
                           " out of range");

  // Everything uses the thin-plate's connectivity: the fitted thin-plate may
  // carry reversed faces (FitResult::patch_flipped), and its normals must
  // keep the thin-plate's side.
  const auto X = points(P), T = points(thin_plate), Y = points(blended);
  const Mesh fit = with_points(thin_plate, points(fitted));
  const auto U = points(fit);
  const auto frames0 = local_frames(thin_plate), frames1 = local_frames(fit);

  DistortionMetrics out;
  out.vertex_shape_error.assign(static_cast<std::size_t>(X.rows()), 0.0);
  double sum_sq = 0.0;
  long count = 0;
  for (const auto& comp : segmentation.components) {
    ComponentDistortion cd;
    const auto& vs = comp.vertices;
    cd.vertices = static_cast<int>(vs.size());
    if (vs.empty()) {
      cd.has_axis = false;
      out.components.push_back(cd);
      continue;
    }
    MatX3 a(vs.size(), 3), b(vs.size(), 3), d0(vs.size(), 3), d1(vs.size(), 3);
    Eigen::RowVector3d tc = Eigen::RowVector3d::Zero();
    for (size_t k = 0; k < vs.size(); ++k) {
      const int i = vs[k];
      a.row(k) = X.row(i);
      b.row(k) = Y.row(i);
      d0.row(k) = (frames0[i].transpose() * (X.row(i) - T.row(i)).transpose()).transpose();
      d1.row(k) = (frames1[i].transpose() * (Y.row(i) - U.row(i)).transpose()).transpose();
      tc += T.row(i);
    }
    tc /= static_cast<double>(vs.size());
    cd.height = d0.rowwise().norm().maxCoeff();
    cd.diameter = (a.colwise().maxCoeff() - a.colwise().minCoeff()).norm();
    const Eigen::VectorXd e = (d1 - d0).rowwise().norm();
    if (cd.height > 0.0) {
      cd.shape_rms = std::sqrt(e.squaredNorm() / static_cast<double>(vs.size())) / cd.height;
      cd.shape_max = e.maxCoeff() / cd.height;
      for (size_t k = 0; k < vs.size(); ++k)
        out.vertex_shape_error[static_cast<std::size_t>(vs[k])] = e(Eigen::Index(k)) / cd.height;
      sum_sq += e.squaredNorm() / (cd.height * cd.height);
    }
    count += static_cast<long>(vs.size());

    // Apex: largest |normal offset|; foot: thin-plate point nearest the centroid.
    Eigen::Index ka = 0, kf = 0;
    d0.col(2).cwiseAbs().maxCoeff(&ka);
    double best = INFINITY;
    for (size_t k = 0; k < vs.size(); ++k) {
      const double dist = (T.row(vs[k]) - tc).squaredNorm();
      if (dist < best) {
        best = dist;
        kf = static_cast<Eigen::Index>(k);
      }
    }
    cd.apex = vs[static_cast<size_t>(ka)];
    cd.foot = vs[static_cast<size_t>(kf)];
    // The axis ends at the centroid of the apex's plateau (the vertices
    // within 1% of its normal offset, same side): the peak of a bump, the
    // middle of a cage's flat top rather than one of its corners.
    Eigen::RowVector3d top0 = Eigen::RowVector3d::Zero(), top1 = Eigen::RowVector3d::Zero();
    int plateau = 0;
    const double peak = d0(ka, 2);
    for (size_t k = 0; k < vs.size(); ++k) {
      const double off = d0(static_cast<Eigen::Index>(k), 2);
      if (off * peak > 0.0 && std::abs(off) >= 0.99 * std::abs(peak)) {
        top0 += X.row(vs[k]);
        top1 += Y.row(vs[k]);
        ++plateau;
      }
    }
    if (plateau == 0) top0 = X.row(cd.apex), top1 = Y.row(cd.apex), plateau = 1;
    top0 /= plateau;
    top1 /= plateau;
    const Eigen::Vector3d axis0 = (top0 - T.row(cd.foot)).transpose();
    const Eigen::Vector3d axis1 = (top1 - U.row(cd.foot)).transpose();
    const auto& F0 = frames0[static_cast<size_t>(cd.foot)];
    const auto& F1 = frames1[static_cast<size_t>(cd.foot)];
    cd.tilt_before = angle_deg(axis0, F0.col(2));
    cd.tilt_after = angle_deg(axis1, F1.col(2));
    cd.tilt_change = angle_deg(F0.transpose() * axis0, F1.transpose() * axis1);
    const double side = d0(ka, 2) < 0.0 ? -1.0 : 1.0;
    cd.has_axis = axis0.squaredNorm() > 0.0 && angle_deg(axis0, side * F0.col(2)) <= kMaxAxisAngleDeg;
    cd.rigid_residual = cd.diameter > 0.0 ? kabsch_rms(a, b) / cd.diameter : 0.0;
    out.components.push_back(cd);
  }
  if (!out.components.empty()) {
    out.shape_rms = count > 0 ? std::sqrt(sum_sq / static_cast<double>(count)) : 0.0;
    for (const auto& c : out.components) {
      out.shape_max = std::max(out.shape_max, c.shape_max);
      if (c.has_axis) {
        out.tilt_change_max = std::max(out.tilt_change_max, c.tilt_change);
        out.tilt_change_mean += c.tilt_change;
        ++out.tilt_components;
      }
      out.rigid_residual_max = std::max(out.rigid_residual_max, c.rigid_residual);
      out.rigid_residual_mean += c.rigid_residual / static_cast<double>(out.components.size());
    }
    if (out.tilt_components > 0) {
      out.tilt_change_mean /= out.tilt_components;
    } else {
      out.tilt_change_max = out.tilt_change_mean = std::numeric_limits<double>::quiet_NaN();
    }
  }

  // Support stretch.
  {
    std::vector<double> er, ar;
    er.reserve(thin_plate.n_edges());
    for (auto eh : thin_plate.edges()) {
      const HH h = thin_plate.halfedge_handle(eh, 0);
      const int i = thin_plate.from_vertex_handle(h).idx(), j = thin_plate.to_vertex_handle(h).idx();
      const double l0 = (T.row(i) - T.row(j)).norm();
      if (l0 > 0.0) er.push_back((U.row(i) - U.row(j)).norm() / l0);
    }
    const MatX3i F = faces(thin_plate);
    // Per-vertex one-ring covariances Σ (u_j − u_i)(t_j − t_i)ᵀ, 𝒫 → 𝒫′.
    std::vector<Eigen::Matrix3d> C(static_cast<size_t>(n), Eigen::Matrix3d::Zero());
    for (auto vh : thin_plate.vertices()) {
      const int i = vh.idx();
      for (auto w : thin_plate.vv_range(vh)) {
        const int j = w.idx();
        C[static_cast<size_t>(i)] += (U.row(j) - U.row(i)).transpose() * (T.row(j) - T.row(i));
      }
    }
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::Vector3d t0 = T.row(F(f, 0)), t1 = T.row(F(f, 1)), t2 = T.row(F(f, 2));
      const Eigen::Vector3d u0 = U.row(F(f, 0)), u1 = U.row(F(f, 1)), u2 = U.row(F(f, 2));
      const Eigen::Vector3d n0 = (t1 - t0).cross(t2 - t0), n1 = (u1 - u0).cross(u2 - u0);
      const double A0 = 0.5 * n0.norm();
      if (A0 == 0.0) {
        ++out.stretch.degenerate_faces;
        continue;
      }
      ar.push_back(0.5 * n1.norm() / A0);
      const Eigen::Matrix3d R = solvers::closest_rotation(
          C[static_cast<size_t>(F(f, 0))] + C[static_cast<size_t>(F(f, 1))] +
          C[static_cast<size_t>(F(f, 2))]);
      if (n1.dot(R * n0) <= 0.0) ++out.stretch.flipped_faces;
    }
    out.stretch.edge_ratio = quantiles5(er);
    out.stretch.area_ratio = quantiles5(ar);
  }

  // Distance from the fitted thin-plate's vertices to the base.
  if (base != nullptr && base->n_vertices() > 0) {
    check_finite(*base, "base");
    const auto B = points(*base);
    const PointTree tree(B);
    double sq = 0.0, mx = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d q = U.row(i).transpose();
      double best = INFINITY;
      for (const auto& hit : tree.nearest(q, options.base_neighbours)) {
        best = std::min(best, hit.squared_distance);
        for (auto fh : base->vf_range(base->vertex_handle(static_cast<unsigned>(hit.index)))) {
          Eigen::Vector3d p[3];
          int k = 0;
          for (auto v : base->fv_range(fh)) p[k++] = B.row(v.idx()).transpose();
          if (k != 3) continue;
          const TrianglePoint t = closest_point_on_triangle(q, p[0], p[1], p[2]);
          best = std::min(best, (t.point - q).squaredNorm());
        }
      }
      sq += best;
      mx = std::max(mx, best);
    }
    const double diag = bounding_box_diagonal(fit);
    out.base.measured = true;
    out.base.rms = n > 0 ? std::sqrt(sq / static_cast<double>(n)) : 0.0;
    out.base.max = std::sqrt(mx);
    out.base.rms_relative = diag > 0 ? out.base.rms / diag : 0.0;
    out.base.max_relative = diag > 0 ? out.base.max / diag : 0.0;
  }
  return out;
}

}  // namespace blend
