#include "libblend/pipeline/gates.h"

#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "libblend/core/geometry.h"
#include "libblend/pipeline/option_check.h"
#include "libblend/pipeline/transfer.h"

namespace blend {

namespace {

using detail::fmt;

// Nearest-rank quantile of the finite values (0 when none).
double finite_quantile(std::vector<double> v, double q) {
  std::vector<double> f;
  for (double x : v)
    if (std::isfinite(x)) f.push_back(x);
  return f.empty() ? 0.0 : quantile(std::move(f), q);
}

struct Flattening {
  double area_q95 = 0.0, angle_q95 = 0.0;
};

// Per-triangle area distortion max(r, 1/r) and angle distortion σ1/σ2 of a
// UV map, 95% quantiles over the triangles that are not flipped. `reversed`:
// the map was made of the mesh with reversed faces (its UV areas are
// positive against those).
Flattening flattening(const Mesh& mesh, const MatX2& uv, bool reversed) {
  const MatX3i F = faces(mesh);
  const auto X = points(mesh);
  std::vector<double> area, angle;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d p0 = X.row(F(f, 0)).transpose(), e1 = X.row(F(f, 1)).transpose() - p0,
                          e2 = X.row(F(f, 2)).transpose() - p0;
    const double a3 = 0.5 * e1.cross(e2).norm();
    const Eigen::Vector2d u1 = (uv.row(F(f, 1)) - uv.row(F(f, 0))).transpose(),
                          u2 = (uv.row(F(f, 2)) - uv.row(F(f, 0))).transpose();
    const double auv = (reversed ? -0.5 : 0.5) * (u1.x() * u2.y() - u1.y() * u2.x());
    if (!(a3 > 0) || !(auv > 0)) continue;
    const double r = auv / a3;
    area.push_back(std::max(r, 1.0 / r));
    // The triangle in its own plane: e1 along x.
    const double l1 = e1.norm();
    const Eigen::Vector3d x = e1 / l1;
    const Eigen::Vector3d y = (e2 - e2.dot(x) * x).normalized();
    Eigen::Matrix2d S, U;
    S << l1, e2.dot(x), 0.0, e2.dot(y);
    U << u1.x(), u2.x(), u1.y(), u2.y();
    const Eigen::JacobiSVD<Eigen::Matrix2d> svd(U * S.inverse());
    const Eigen::Vector2d s = svd.singularValues();
    angle.push_back(s[1] > 0 ? s[0] / s[1] : std::numeric_limits<double>::infinity());
  }
  return {finite_quantile(area, 0.95), finite_quantile(angle, 0.95)};
}

}  // namespace

double facing_away_share(const Mesh& mesh) {
  if (mesh.n_faces() == 0) return 0.0;
  const MatX3 N = face_normals(mesh);
  const Eigen::VectorXd A = face_areas(mesh);
  const Eigen::Vector3d mean = N.transpose() * A;
  const double total = A.sum();
  if (!(total > 0)) return 0.0;
  if (!(mean.norm() > 1e-12 * total)) return 0.5;
  double away = 0.0;
  for (Eigen::Index f = 0; f < N.rows(); ++f)
    if (N.row(f).dot(mean) <= 0) away += A[f];
  return away / total;
}

GateResult height_field_gate(const Mesh& patch, const QualityGateOptions& o) {
  const double away = facing_away_share(patch);
  const bool passed = away <= o.max_facing_away;
  return {"height_field", "patch", away, o.max_facing_away, passed,
          fmt(100.0 * away) + "% of the patch's area faces away from its mean normal" +
              (passed ? ""
                      : ": the patch is no height field over its mean plane (it folds over or "
                        "wraps around), so it cannot be flattened onto the base without "
                        "distortion")};
}

std::vector<GateResult> stage_gates(const Mesh& patch, const PreparedTransfer& p,
                                    const QualityGateOptions& o) {
  std::vector<GateResult> g;
  if (!o.enabled) return g;
  auto add = [&](const std::string& name, const std::string& stage, double value,
                 double threshold, bool passed, const std::string& message) {
    g.push_back({name, stage, value, threshold, passed, message});
  };

  const double n = static_cast<double>(patch.n_vertices());
  const double share = n > 0 ? static_cast<double>(p.segmentation.feature.size()) / n : 0.0;
  add("feature_share", "segment", share, o.max_feature_share, share <= o.max_feature_share,
      fmt(100.0 * share) + "% of the patch's vertices are features" +
          (share <= o.max_feature_share
               ? ""
               : ": too little smooth support to fit (raise --threshold or cut a larger patch)"));

  // Boundary vertices next to a feature vertex: where detail is cut off.
  {
    int rim = 0, cut = 0;
    for (auto v : patch.vertices()) {
      if (!patch.is_boundary(v)) continue;
      ++rim;
      bool next_to_feature = p.segmentation.is_feature[static_cast<size_t>(v.idx())] != 0;
      for (auto w : patch.vv_range(v))
        next_to_feature = next_to_feature || p.segmentation.is_feature[static_cast<size_t>(w.idx())];
      cut += next_to_feature ? 1 : 0;
    }
    const double cut_share = rim > 0 ? static_cast<double>(cut) / rim : 0.0;
    const bool passed = cut_share <= o.max_feature_boundary;
    add("feature_boundary", "segment", cut_share, o.max_feature_boundary, passed,
        fmt(100.0 * cut_share) + "% of the patch boundary runs next to features" +
            (passed ? ""
                    : ": the features are cut off there, so their height is lost near the "
                      "boundary (cut a larger patch around them)"));
  }

  const FitResult& fit = p.fit;
  const struct {
    const char* what;
    const Mesh* mesh;
    const ParameterizeResult* uv;
    bool reversed;
  } flats[] = {{"patch", &p.thin_plate.mesh, &fit.patch_uv, fit.patch_flipped},
               {"base region", &fit.region.mesh, &fit.region_uv, false}};
  for (const auto& f : flats) {
    const std::string who = std::string("the ") + f.what + "'s flattening";
    const Flattening d = flattening(*f.mesh, f.uv->uv, f.reversed);
    add("flatten_area", "fit", d.area_q95, o.max_area_distortion,
        d.area_q95 <= o.max_area_distortion,
        who + ": 95% of its triangles change area by at most a factor " + fmt(d.area_q95));
    add("flatten_angle", "fit", d.angle_q95, o.max_angle_distortion,
        d.angle_q95 <= o.max_angle_distortion,
        who + ": 95% of its triangles have an angle distortion of at most " + fmt(d.angle_q95));
    const int flips = f.uv->distortion.flipped;
    add("flatten_flips", "fit", flips, o.max_flips, flips <= o.max_flips,
        who + ": " + std::to_string(flips) + " flipped triangles");
    const bool blocked = f.uv->report.stop == solvers::ArapStop::blocked;
    add("flatten_stopped", "fit", blocked ? 1 : 0, 0, !blocked,
        who + (blocked ? ": its line search stopped blocked (a triangle was about to flip)"
                       : ": its iterations ended normally"));
  }

  // Edge stretch of the fitted thin-plate against the thin-plate.
  {
    const Mesh& plate = p.thin_plate.mesh;
    const auto A = points(plate);
    const auto B = points(fit.fitted);
    std::vector<double> ratio;
    ratio.reserve(plate.n_edges());
    for (auto e : plate.edges()) {
      const HH h = plate.halfedge_handle(e, 0);
      const int a = plate.from_vertex_handle(h).idx(), b = plate.to_vertex_handle(h).idx();
      const double l0 = (A.row(a) - A.row(b)).norm(), l1 = (B.row(a) - B.row(b)).norm();
      if (l0 > 0 && l1 > 0) ratio.push_back(std::max(l1 / l0, l0 / l1));
    }
    const double q = finite_quantile(ratio, 0.95);
    add("mapped_stretch", "fit", q, o.max_mapped_stretch, q <= o.max_mapped_stretch,
        "95% of the fitted thin-plate's edges change length by at most a factor " + fmt(q));
  }
  add("projected_outside", "fit", fit.projected_outside, 0, fit.projected_outside == 0,
      std::to_string(fit.projected_outside) + " thin-plate vertices snapped onto the region's rim");
  return g;
}

}  // namespace blend
