#include "libblend/merge/morph.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "libblend/analysis/quality.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/refine.h"
#include "libblend/core/spatial.h"
#include "solvers/common/timer.h"

namespace blend {

namespace {

std::string num(double x) {
  std::ostringstream s;
  s.precision(4);
  s << x;
  return s.str();
}

[[noreturn]] void fail(const std::string& what) { throw InvalidInput("morph: " + what); }

Eigen::Vector3d to_eigen(const Mesh::Point& p) { return {p[0], p[1], p[2]}; }

// Checks that `transfer` is a complete result computed on `base`.
void check_transfer(const Mesh& base, const TransferResult& t) {
  const Mesh& P = t.blended;
  if (P.n_vertices() == 0 || P.n_faces() == 0)
    fail("the transfer has no blended patch (run blend::transfer on this base first)");
  const auto n = static_cast<Eigen::Index>(P.n_vertices());
  if (t.fit.aligned_uv.rows() != n)
    fail("the transfer's aligned patch UV has " + std::to_string(t.fit.aligned_uv.rows()) +
         " rows for " + std::to_string(n) + " blended patch vertices");
  if (!t.fit.aligned_uv.allFinite()) fail("the transfer's aligned patch UV is not finite");
  if (!points(P).allFinite()) fail("the blended patch has non-finite coordinates");
  const Region& reg = t.fit.region;
  const auto r = static_cast<Eigen::Index>(reg.mesh.n_vertices());
  if (r == 0 || reg.mesh.n_faces() == 0) fail("the transfer has no base region");
  if (t.fit.region_uv.uv.rows() != r)
    fail("the transfer's region UV has " + std::to_string(t.fit.region_uv.uv.rows()) +
         " rows for " + std::to_string(r) + " region vertices");
  if (!t.fit.region_uv.uv.allFinite()) fail("the transfer's region UV is not finite");
  if (static_cast<Eigen::Index>(reg.base_vertex.size()) != r ||
      reg.base_face.size() != reg.mesh.n_faces())
    fail("the transfer's region maps do not match its region mesh");
  const int nb = static_cast<int>(base.n_vertices()), fb = static_cast<int>(base.n_faces());
  const double tol = 1e-9 * std::max(bounding_box_diagonal(base), 1e-300);
  for (Eigen::Index i = 0; i < r; ++i) {
    const int b = reg.base_vertex[static_cast<size_t>(i)];
    if (b < 0 || b >= nb)
      fail("the transfer was computed on another base: region vertex " + std::to_string(i) +
           " maps to base vertex " + std::to_string(b) + " of " + std::to_string(nb));
    const auto d = (reg.mesh.point(VH(static_cast<int>(i))) - base.point(VH(b))).norm();
    if (!(d <= tol))
      fail("the transfer was computed on another base: region vertex " + std::to_string(i) +
           " is " + num(d) + " away from base vertex " + std::to_string(b));
  }
  for (size_t f = 0; f < reg.base_face.size(); ++f) {
    const int g = reg.base_face[f];
    if (g < 0 || g >= fb)
      fail("the transfer was computed on another base: region face " + std::to_string(f) +
           " maps to base face " + std::to_string(g) + " of " + std::to_string(fb));
  }
}

// Refinement and morphing state on the working copy of the base.
class Morpher {
 public:
  Morpher(const Mesh& base, const TransferResult& t, const MorphOptions& o)
      : t_(t),
        o_(o),
        FP_(faces(t.blended)),
        footprint_(t.fit.aligned_uv, FP_),
        mesh_(base) {
    const auto& auv = t.fit.aligned_uv;
    const double diag = (auv.colwise().maxCoeff() - auv.colwise().minCoeff()).norm();
    tol_ = o.tolerance * diag;
    const Region& reg = t.fit.region;
    const auto& ruv = t.fit.region_uv.uv;
    const size_t nb = mesh_.n_vertices();
    uv_.assign(nb, Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
    has_uv_.assign(nb, 0);
    inside_.assign(nb, -1);
    for (size_t i = 0; i < reg.base_vertex.size(); ++i) {
      const auto b = static_cast<size_t>(reg.base_vertex[i]);
      uv_[b] = ruv.row(static_cast<Eigen::Index>(i)).transpose();
      has_uv_[b] = 1;
    }
    region_face_.assign(mesh_.n_faces(), 0);
    for (int g : reg.base_face) region_face_[static_cast<size_t>(g)] = 1;
    face_patch_.assign(mesh_.n_faces(), {});
  }

  // Locates every patch vertex in the region's UV map (each one goes into
  // the base face under it) and checks that the footprint stays clear of the
  // region's boundary.
  void locate_patch() {
    const Region& reg = t_.fit.region;
    const MatX3i FR = faces(reg.mesh);
    const auto& ruv = t_.fit.region_uv.uv;
    const TriangleLocator2 region_loc(ruv, FR);
    const double rdiag = (ruv.colwise().maxCoeff() - ruv.colwise().minCoeff()).norm();
    const auto& auv = t_.fit.aligned_uv;
    int outside = 0, example = -1;
    for (Eigen::Index p = 0; p < auv.rows(); ++p) {
      const auto loc = region_loc.locate(auv.row(p).transpose(), 1e-9 * rdiag);
      if (loc.face < 0) {
        if (outside++ == 0) example = static_cast<int>(p);
        continue;
      }
      face_patch_[static_cast<size_t>(reg.base_face[static_cast<size_t>(loc.face)])].push_back(
          static_cast<int>(p));
    }
    if (outside > 0)
      fail(std::to_string(outside) + " patch vertices lie outside the base region's UV map (e.g. " +
           "patch vertex " + std::to_string(example) +
           "): the transfer's region does not cover the patch; grow the region "
           "(FitOptions::footprint_margin / geodesic_margin)");
    int touching = 0, example_base = -1;
    for (auto v : reg.mesh.vertices()) {
      if (!reg.mesh.is_boundary(v)) continue;
      const int b = reg.base_vertex[static_cast<size_t>(v.idx())];
      if (is_inside(VH(b))) {
        if (touching++ == 0) example_base = b;
      }
    }
    if (touching > 0)
      fail("the patch footprint reaches the boundary of the base region (" +
           std::to_string(touching) + " region boundary vertices inside it, e.g. base vertex " +
           std::to_string(example_base) +
           "): base vertices outside the region would have to move too; grow the region so that "
           "it surrounds the patch with a margin (FitOptions::footprint_margin / "
           "geodesic_margin)");
  }

  void refine(double e) {
    // Estimate first: longest-edge bisection to edges ≤ e leaves triangles
    // of about e²/4 area, i.e. about 2·area/e² vertices on the footprint.
    const double area = surface_area(t_.fit.fitted.n_faces() > 0 ? t_.fit.fitted : t_.blended);
    const double estimate = 2.0 * area / (e * e);
    const double h = mean_edge_length(t_.fit.fitted.n_faces() > 0 ? t_.fit.fitted : t_.blended);
    auto too_many = [&](const std::string& how) {
      fail("refine_edge " + num(e) + " would add " + how + " vertices, more than max_added_vertices " +
           std::to_string(o_.max_added_vertices) + " (footprint area " + num(area) +
           "); use a refine edge near the patch's mean edge length " + num(h));
    };
    if (estimate > static_cast<double>(o_.max_added_vertices))
      too_many("about " + std::to_string(static_cast<long long>(estimate)));

    const BisectResult b = bisect_long_edges(
        mesh_, e, o_.max_added_vertices, [&](FH f) { return touched(f); },
        [&](const EdgeSplit& split) {
          const auto a = static_cast<size_t>(split.a.idx()), c = static_cast<size_t>(split.b.idx());
          uv_.push_back(0.5 * (uv_[a] + uv_[c]));
          has_uv_.push_back(1);
          inside_.push_back(-1);
          char region[2];
          pool_.clear();
          for (int k = 0; k < 2; ++k) {
            const FH f = split.faces[k];
            region[k] = f.is_valid() ? region_face_[static_cast<size_t>(f.idx())] : 0;
            if (!f.is_valid()) continue;
            auto& l = face_patch_[static_cast<size_t>(f.idx())];
            pool_.insert(pool_.end(), l.begin(), l.end());
            l.clear();
          }
          region_face_.resize(mesh_.n_faces(), 0);
          face_patch_.resize(mesh_.n_faces());
          for (size_t k = 0; k < split.around.size(); ++k)
            region_face_[static_cast<size_t>(split.around[k].idx())] = region[split.side[k]];
          // Hand the patch vertices of the two old faces to the sub-face holding them.
          for (int p : pool_) {
            const Eigen::Vector2d q = t_.fit.aligned_uv.row(p).transpose();
            FH best;
            double best_w = -std::numeric_limits<double>::infinity();
            for (FH f : split.around) {
              Eigen::Vector2d u[3];
              int k = 0;
              for (auto v : mesh_.fv_range(f)) u[k++] = uv_[static_cast<size_t>(v.idx())];
              const Eigen::Vector3d w = barycentric_2d(q, u[0], u[1], u[2]);
              if (w.allFinite() && w.minCoeff() > best_w) {
                best_w = w.minCoeff();
                best = f;
              }
            }
            if (best.is_valid()) face_patch_[static_cast<size_t>(best.idx())].push_back(p);
          }
        });
    vertices_added_ += b.vertices_added;
    if (b.limit_reached) too_many("at least " + std::to_string(vertices_added_ + 1));
  }

  void morph(MorphResult& r) {
    const MatX3 before = points(mesh_);
    const auto P = points(t_.blended);
    const auto n = static_cast<int>(mesh_.n_vertices());
    std::vector<char> moved(static_cast<size_t>(n), 0);
    for (int v = 0; v < n; ++v) {
      if (!has_uv_[static_cast<size_t>(v)]) continue;
      const auto loc = footprint_.locate(uv_[static_cast<size_t>(v)], tol_);
      if (loc.face < 0) continue;
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) x += loc.bary[k] * P.row(FP_(loc.face, k)).transpose();
      mesh_.set_point(VH(v), Mesh::Point(x.x(), x.y(), x.z()));
      moved[static_cast<size_t>(v)] = 1;
      r.moved.push_back(v);
    }
    // Folds and the footprint faces.
    for (auto f : mesh_.faces()) {
      int k = 0, nm = 0;
      Eigen::Vector3d x0[3], x1[3];
      for (auto v : mesh_.fv_range(f)) {
        x0[k] = before.row(v.idx()).transpose();
        x1[k] = to_eigen(mesh_.point(v));
        nm += moved[static_cast<size_t>(v.idx())];
        ++k;
      }
      if (nm == 0) continue;
      if (nm == 3) ++r.footprint_faces;
      const Eigen::Vector3d n0 = (x0[1] - x0[0]).cross(x0[2] - x0[0]);
      const Eigen::Vector3d n1 = (x1[1] - x1[0]).cross(x1[2] - x1[0]);
      if (n0.dot(n1) < 0.0) ++r.flipped_faces;
    }
    // Longest edge of the faces overlapping the footprint (on the base,
    // before morphing).
    for (auto f : mesh_.faces()) {
      if (!touched(f)) continue;
      for (auto h : mesh_.fh_range(f)) {
        const HH hh = h;
        const Eigen::Vector3d d = before.row(mesh_.to_vertex_handle(hh).idx()) -
                                  before.row(mesh_.from_vertex_handle(hh).idx());
        r.max_footprint_edge = std::max(r.max_footprint_edge, d.norm());
      }
    }
  }

  Mesh& mesh() { return mesh_; }
  int vertices_added() const { return vertices_added_; }

 private:
  bool is_inside(VH v) {
    auto& s = inside_[static_cast<size_t>(v.idx())];
    if (s < 0)
      s = has_uv_[static_cast<size_t>(v.idx())] &&
                  footprint_.locate(uv_[static_cast<size_t>(v.idx())], tol_).face >= 0
              ? 1
              : 0;
    return s == 1;
  }

  // A region face that overlaps the footprint: a vertex inside it, or a
  // patch vertex in it.
  bool touched(FH f) {
    if (!f.is_valid() || !region_face_[static_cast<size_t>(f.idx())]) return false;
    if (!face_patch_[static_cast<size_t>(f.idx())].empty()) return true;
    for (auto v : mesh_.fv_range(f))
      if (is_inside(v)) return true;
    return false;
  }

  const TransferResult& t_;
  const MorphOptions& o_;
  MatX3i FP_;
  TriangleLocator2 footprint_;
  Mesh mesh_;
  double tol_ = 0.0;
  std::vector<Eigen::Vector2d> uv_;
  std::vector<char> has_uv_;
  std::vector<signed char> inside_;
  std::vector<char> region_face_;
  std::vector<std::vector<int>> face_patch_;
  std::vector<int> pool_;  // patch vertices of the faces being split
  int vertices_added_ = 0;
};

// Sample points of the given faces: vertices, edge midpoints, centroids.
template <typename FaceFilter>
std::vector<Eigen::Vector3d> samples(const Mesh& mesh, FaceFilter&& keep) {
  std::vector<Eigen::Vector3d> s;
  std::vector<char> vertex_done(mesh.n_vertices(), 0);
  for (auto f : mesh.faces()) {
    if (!keep(f)) continue;
    Eigen::Vector3d x[3];
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      x[k++] = to_eigen(mesh.point(v));
      if (!vertex_done[static_cast<size_t>(v.idx())]) {
        vertex_done[static_cast<size_t>(v.idx())] = 1;
        s.push_back(x[k - 1]);
      }
    }
    s.push_back((x[0] + x[1] + x[2]) / 3.0);
    for (int i = 0; i < 3; ++i) s.push_back(0.5 * (x[i] + x[(i + 1) % 3]));
  }
  return s;
}

}  // namespace

double refine_edge_for(const TransferResult& transfer, double factor) {
  if (!(factor > 0.0) || !std::isfinite(factor))
    throw InvalidInput("morph: the refine factor must be positive and finite, got " + num(factor));
  const Mesh& m = transfer.fit.fitted.n_faces() > 0 ? transfer.fit.fitted : transfer.blended;
  if (m.n_faces() == 0)
    throw InvalidInput("morph: the transfer has no fitted patch to take the edge length from");
  return factor * mean_edge_length(m);
}

MorphResult morph(const Mesh& base, const TransferResult& transfer, const MorphOptions& options) {
  if (!std::isfinite(options.refine_edge) || options.refine_edge < 0.0)
    fail("refine_edge must be 0 (no refinement) or a positive length, got " +
         num(options.refine_edge));
  if (!(options.tolerance >= 0.0) || !std::isfinite(options.tolerance))
    fail("tolerance must be finite and >= 0, got " + num(options.tolerance));
  if (options.max_added_vertices < 0)
    fail("max_added_vertices must be >= 0, got " + std::to_string(options.max_added_vertices));
  if (base.n_vertices() == 0 || base.n_faces() == 0) fail("the base has no faces");
  check_transfer(base, transfer);

  MorphResult r;
  Timer t0;
  Morpher m(base, transfer, options);
  m.locate_patch();
  if (options.refine_edge > 0.0) m.refine(options.refine_edge);
  r.seconds_refine = t0.seconds();
  t0.restart();
  m.morph(r);
  r.seconds_morph = t0.seconds();
  r.vertices_added = m.vertices_added();
  r.faces_added = static_cast<int>(m.mesh().n_faces() - base.n_faces());
  r.mesh = std::move(m.mesh());
  if (!points(r.mesh).allFinite()) fail("internal error: a morphed position is not finite");
  if (r.moved.empty())
    r.warnings.push_back("no base vertex lies inside the patch footprint: the base is unchanged"
                         " (refine the base with refine_edge to represent the patch)");
  if (r.flipped_faces > 0)
    r.warnings.push_back(std::to_string(r.flipped_faces) +
                         " morphed faces turned by more than 90 degrees (folds); refine the base "
                         "inside the footprint");
  const double h = refine_edge_for(transfer);
  if (options.refine_edge == 0.0 && r.max_footprint_edge > 2.0 * h)
    r.warnings.push_back("the base is coarser than the patch under the footprint (longest edge " +
                         num(r.max_footprint_edge) + ", patch mean edge " + num(h) +
                         "): features are creased; refine with refine_edge near " + num(h));
  return r;
}

MorphDeviation morph_deviation(const Mesh& base, const TransferResult& transfer,
                               const MorphResult& morphed) {
  const Mesh& P = transfer.blended;
  if (P.n_faces() == 0 || morphed.mesh.n_faces() == 0)
    throw InvalidInput("morph: nothing to measure (empty blended patch or morphed mesh)");
  const auto X = points(P);
  const double diag = bounding_box_diagonal(P);
  const Eigen::Vector3d lo = X.colwise().minCoeff().transpose().array() - diag;
  const Eigen::Vector3d hi = X.colwise().maxCoeff().transpose().array() + diag;

  MorphDeviation d;
  const SurfaceLocator morph_surface(morphed.mesh, lo, hi, "morphed"), patch_surface(P, "blended patch"),
      base_surface(base, lo, hi, "base");

  const auto ps = samples(P, [](FH) { return true; });
  double sum2 = 0.0;
  for (const auto& x : ps) {
    const double d2 = morph_surface.squared_distance(x);
    d.patch_to_mesh = std::max(d.patch_to_mesh, std::sqrt(d2));
    sum2 += d2;
  }
  d.rms = std::sqrt(sum2 / static_cast<double>(ps.size()));
  for (auto v : P.vertices())
    d.feature_height =
        std::max(d.feature_height, base_surface.distance(to_eigen(P.point(v))));

  std::vector<char> moved(morphed.mesh.n_vertices(), 0);
  for (int v : morphed.moved)
    if (v >= 0 && v < static_cast<int>(moved.size())) moved[static_cast<size_t>(v)] = 1;
  const auto ms = samples(morphed.mesh, [&](FH f) {
    for (auto v : morphed.mesh.fv_range(f))
      if (!moved[static_cast<size_t>(v.idx())]) return false;
    return true;
  });
  for (const auto& x : ms)
    d.mesh_to_patch = std::max(d.mesh_to_patch, patch_surface.distance(x));
  d.hausdorff = std::max(d.patch_to_mesh, d.mesh_to_patch);
  return d;
}

}  // namespace blend
