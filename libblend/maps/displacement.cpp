#include "libblend/maps/displacement.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <sstream>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/refine.h"
#include "libblend/core/surface_tree.h"
#include "libblend/core/spatial.h"
#include "libblend/pipeline/region.h"
#include "solvers/common/timer.h"

namespace blend {

namespace {

using MatX2 = solvers::MatX2;

Eigen::Matrix2d rotation(double angle) {
  Eigen::Matrix2d R;
  R << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  return R;
}

bool all_finite(const Eigen::Ref<const Eigen::MatrixXd>& m) { return m.allFinite(); }

/// Signed area of UV triangle f.
double uv_area(const MatX2& uv, const MatX3i& F, Eigen::Index f) {
  const Eigen::Vector2d a = uv.row(F(f, 0)), b = uv.row(F(f, 1)), c = uv.row(F(f, 2));
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

/// Projection of `reference` onto the plane ⟂ n, with the documented
/// fallbacks (+y, then +z) when it is shorter than 0.1·|reference|. Returns
/// the zero vector when reference is zero.
Eigen::Vector3d tangent_reference(const Eigen::Vector3d& reference, const Eigen::Vector3d& n) {
  const double len = reference.norm();
  if (len == 0.0) return Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& r : {Eigen::Vector3d(reference / len), Eigen::Vector3d::UnitY().eval(),
                                   Eigen::Vector3d::UnitZ().eval()}) {
    const Eigen::Vector3d p = r - r.dot(n) * n;
    if (p.norm() >= 0.1) return p.normalized();
  }
  return Eigen::Vector3d::Zero();  // unreachable for a unit n
}

/// Angle (radians) of the tangent direction r in the frame (t_u, t_v).
double frame_angle(const Eigen::Vector3d& r, const Eigen::Vector3d& tu, const Eigen::Vector3d& tv) {
  return std::atan2(r.dot(tv), r.dot(tu));
}

}  // namespace

// ---------------------------------------------------------------------------
// DisplacementMap
// ---------------------------------------------------------------------------

double DisplacementMap::texel_size() const {
  return width > 0 ? (uv_max.x() - uv_min.x()) / width : 0.0;
}

void DisplacementMap::check(const std::string& what) const {
  auto fail = [&](const std::string& m) { throw InvalidInput(what + ": " + m); };
  if (width < 1 || height < 1)
    fail("image size " + std::to_string(width) + " x " + std::to_string(height) +
         " is empty (width and height must be >= 1)");
  const std::size_t n = texels();
  const std::pair<const char*, const std::vector<float>*> channels[] = {
      {"X", &dx}, {"Y", &dy}, {"Z", &dz}, {"height", &height_channel}, {"mask", &mask}};
  for (const auto& [name, c] : channels) {
    if (c->size() != n)
      fail(std::string("channel ") + name + " has " + std::to_string(c->size()) +
           " values, expected width*height = " + std::to_string(n));
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite((*c)[i]))
        fail(std::string("channel ") + name + " has a non-finite value at texel (" +
             std::to_string(i % width) + ", " + std::to_string(i / width) + ")");
  }
  for (std::size_t i = 0; i < n; ++i)
    if (mask[i] < 0.0f || mask[i] > 1.0f)
      fail("mask value " + std::to_string(mask[i]) + " at texel (" + std::to_string(i % width) +
           ", " + std::to_string(i / width) + ") is outside [0, 1]");
  if (!uv_min.allFinite() || !uv_max.allFinite() || !origin.allFinite())
    fail("uv_min, uv_max and origin must be finite");
  if (!(uv_max.x() > uv_min.x()) || !(uv_max.y() > uv_min.y()))
    fail("uv_max must exceed uv_min in both coordinates");
  const double tu = (uv_max.x() - uv_min.x()) / width, tv = (uv_max.y() - uv_min.y()) / height;
  if (std::abs(tu - tv) > 1e-6 * std::max(tu, tv))
    fail("texels are not square: " + std::to_string(tu) + " x " + std::to_string(tv) +
         " UV units (the UV rectangle and the image size disagree)");
  if (!std::isfinite(uv_to_world) || !(uv_to_world > 0.0))
    fail("uv_to_world must be finite and > 0");
}

DisplacementSample sample_displacement_map(const DisplacementMap& map, const Eigen::Vector2d& uv) {
  DisplacementSample s;
  if (map.width < 1 || map.height < 1) return s;
  if (!(uv.x() >= map.uv_min.x() && uv.x() <= map.uv_max.x() && uv.y() >= map.uv_min.y() &&
        uv.y() <= map.uv_max.y()))
    return s;
  s.inside = true;
  const double tau = map.texel_size();
  const double fx = (uv.x() - map.uv_min.x()) / tau - 0.5;
  const double fy = (map.uv_max.y() - uv.y()) / tau - 0.5;
  const double x0f = std::floor(fx), y0f = std::floor(fy);
  const double ax = fx - x0f, ay = fy - y0f;
  auto clampi = [](double i, int n) { return int(std::clamp(i, 0.0, double(n - 1))); };
  const int c0 = clampi(x0f, map.width), c1 = clampi(x0f + 1, map.width);
  const int r0 = clampi(y0f, map.height), r1 = clampi(y0f + 1, map.height);
  const std::size_t i00 = std::size_t(r0) * map.width + c0, i01 = std::size_t(r0) * map.width + c1,
                    i10 = std::size_t(r1) * map.width + c0, i11 = std::size_t(r1) * map.width + c1;
  const double w00 = (1 - ax) * (1 - ay), w01 = ax * (1 - ay), w10 = (1 - ax) * ay, w11 = ax * ay;
  auto bil = [&](const std::vector<float>& c) {
    return w00 * c[i00] + w01 * c[i01] + w10 * c[i10] + w11 * c[i11];
  };
  s.d = Eigen::Vector3d(bil(map.dx), bil(map.dy), bil(map.dz));
  s.height = bil(map.height_channel);
  s.mask = bil(map.mask);
  return s;
}

// ---------------------------------------------------------------------------
// Frames
// ---------------------------------------------------------------------------

TangentFrames tangent_frames(const Mesh& mesh, const Eigen::Ref<const solvers::MatX2>& uv) {
  const Eigen::Index n = Eigen::Index(mesh.n_vertices());
  if (uv.rows() != n)
    throw InvalidInput("tangent frames: UV map has " + std::to_string(uv.rows()) +
                       " rows, the mesh " + std::to_string(n) + " vertices");
  const MatX3i F = faces(mesh);
  const ConstPointsMap V = points(mesh);
  TangentFrames fr;
  fr.n = vertex_normals(mesh);
  MatX3 du = MatX3::Zero(n, 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d x0 = V.row(F(f, 0)), x1 = V.row(F(f, 1)), x2 = V.row(F(f, 2));
    const Eigen::Vector2d u0 = uv.row(F(f, 0)), u1 = uv.row(F(f, 1)), u2 = uv.row(F(f, 2));
    Eigen::Matrix2d U;
    U.col(0) = u1 - u0;
    U.col(1) = u2 - u0;
    const double det = U.determinant();
    if (!(std::abs(det) > 0.0)) continue;  // degenerate UV triangle: no gradient
    Eigen::Matrix<double, 3, 2> E;
    E.col(0) = x1 - x0;
    E.col(1) = x2 - x0;
    const Eigen::Matrix<double, 3, 2> J = E * U.inverse();  // columns ∂x/∂u, ∂x/∂v
    const double area = 0.5 * (x1 - x0).cross(x2 - x0).norm();
    for (int k = 0; k < 3; ++k) du.row(F(f, k)) += area * J.col(0).transpose();
  }
  fr.tu.resize(n, 3);
  fr.tv.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Vector3d nn = fr.n.row(i);
    if (nn.squaredNorm() == 0.0) nn = Eigen::Vector3d::UnitZ();
    Eigen::Vector3d t = du.row(i);
    t -= t.dot(nn) * nn;
    if (!(t.norm() > 1e-300)) {  // no usable gradient: any tangent
      t = std::abs(nn.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
      t -= t.dot(nn) * nn;
    }
    t.normalize();
    fr.n.row(i) = nn;
    fr.tu.row(i) = t;
    fr.tv.row(i) = nn.cross(t);
  }
  return fr;
}

// ---------------------------------------------------------------------------
// Export
// ---------------------------------------------------------------------------

MakeMapResult make_displacement_map(const Mesh& patch, const Mesh& thin_plate,
                                    const Eigen::Ref<const solvers::MatX2>& uv_in,
                                    const std::vector<std::uint8_t>& mask_in,
                                    const MakeMapOptions& o) {
  const Timer t0;
  const std::string what = "displacement map export";
  auto fail = [&](const std::string& m) { throw InvalidInput(what + ": " + m); };
  if (o.resolution != 0 && (o.resolution < 2 || o.resolution > 8192))
    fail("resolution " + std::to_string(o.resolution) + " is outside [2, 8192] (0: automatic)");
  if (o.padding < 0 || o.padding > 64)
    fail("padding " + std::to_string(o.padding) + " is outside [0, 64]");
  if (!o.reference.allFinite()) fail("reference direction must be finite");
  if (!std::isfinite(o.uv_to_world) || o.uv_to_world < 0.0)
    fail("uv_to_world must be finite and >= 0 (0 = measure it)");

  const Eigen::Index n = Eigen::Index(patch.n_vertices());
  if (n == 0 || patch.n_faces() == 0) fail("the patch has no vertices or no faces");
  if (Eigen::Index(thin_plate.n_vertices()) != n || thin_plate.n_faces() != patch.n_faces())
    fail("the thin-plate has " + std::to_string(thin_plate.n_vertices()) + " vertices and " +
         std::to_string(thin_plate.n_faces()) + " faces, the patch " + std::to_string(n) +
         " and " + std::to_string(patch.n_faces()) + " (they must share the connectivity)");
  const MatX3i F = faces(patch);
  if (faces(thin_plate) != F)
    fail("the thin-plate's faces differ from the patch's (they must share the connectivity)");
  if (uv_in.rows() != n)
    fail("the UV map has " + std::to_string(uv_in.rows()) + " rows, the patch " +
         std::to_string(n) + " vertices");
  if (!mask_in.empty() && Eigen::Index(mask_in.size()) != n)
    fail("the mask has " + std::to_string(mask_in.size()) + " values, the patch " +
         std::to_string(n) + " vertices");
  const ConstPointsMap P = points(patch), T = points(thin_plate);
  if (!all_finite(P)) fail("the patch has non-finite coordinates");
  if (!all_finite(T)) fail("the thin-plate has non-finite coordinates");
  if (!uv_in.allFinite()) fail("the UV map has non-finite coordinates");

  int flipped = 0;
  MatX2 uv = uv_in;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (!(uv_area(uv, F, f) > 0.0)) ++flipped;
  if (flipped > 0)
    fail(std::to_string(flipped) + " UV triangles have non-positive signed area (the map must "
         "be injective and keep the normals' orientation; see parameterize.h)");

  std::vector<float> vmask(n, 1.0f);
  bool any_mask = false;
  if (!mask_in.empty())
    for (Eigen::Index i = 0; i < n; ++i) {
      vmask[i] = mask_in[i] ? 1.0f : 0.0f;
      any_mask |= mask_in[i] != 0;
    }

  MakeMapResult res;
  // Anchor: the vertex nearest (in UV) to the centroid of the masked vertices.
  if (o.anchor >= 0) {
    if (o.anchor >= n)
      fail("anchor vertex " + std::to_string(o.anchor) + " is out of range (the patch has " +
           std::to_string(n) + " vertices)");
    res.anchor = o.anchor;
  } else {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    int cnt = 0;
    for (Eigen::Index i = 0; i < n; ++i)
      if (!any_mask || vmask[i] > 0) {
        c += uv.row(i).transpose();
        ++cnt;
      }
    c /= cnt;
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d2 = (uv.row(i).transpose() - c).squaredNorm();
      if (d2 < best) best = d2, res.anchor = int(i);
    }
  }

  // Align the u axis with the reference direction at the anchor.
  {
    const TangentFrames fr = tangent_frames(thin_plate, uv);
    const Eigen::Vector3d r = tangent_reference(o.reference, fr.n.row(res.anchor).transpose());
    if (r.squaredNorm() > 0.0) {
      const double alpha = frame_angle(r, fr.tu.row(res.anchor), fr.tv.row(res.anchor));
      const Eigen::Vector2d a = uv.row(res.anchor);
      const Eigen::Matrix2d R = rotation(-alpha);
      for (Eigen::Index i = 0; i < n; ++i)
        uv.row(i) = (a + R * (uv.row(i).transpose() - a)).transpose();
      res.rotation_deg = -alpha * 180.0 / M_PI;
    }
  }
  const TangentFrames fr = tangent_frames(thin_plate, uv);

  // Per-vertex frame displacements.
  res.frame_displacement.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d d = (P.row(i) - T.row(i)).transpose();
    res.max_displacement = std::max(res.max_displacement, d.norm());
    res.frame_displacement.row(i) << d.dot(fr.tu.row(i)), d.dot(fr.tv.row(i)), d.dot(fr.n.row(i));
  }

  // Metadata.
  DisplacementMap& m = res.map;
  double area3 = 0.0, area2 = 0.0;
  const Eigen::VectorXd A3 = face_areas(thin_plate);
  for (Eigen::Index f = 0; f < F.rows(); ++f) area3 += A3[f], area2 += uv_area(uv, F, f);
  m.uv_to_world = o.uv_to_world > 0.0 ? o.uv_to_world : std::sqrt(area3 / area2);
  if (!std::isfinite(m.uv_to_world) || !(m.uv_to_world > 0.0))
    fail("could not measure uv_to_world (zero thin-plate area)");
  const Eigen::Vector2d lo = uv.colwise().minCoeff(), hi = uv.colwise().maxCoeff();
  const Eigen::Vector2d ext = hi - lo;
  int resolution = o.resolution;
  if (resolution == 0) {
    double edges = 0.0;
    int count = 0;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k, ++count)
        edges += (uv.row(F(f, k)) - uv.row(F(f, (k + 1) % 3))).norm();
    const double mean_edge = count > 0 ? edges / count : 0.0;
    const double wanted = mean_edge > 0.0 ? std::ceil(kAutoTexelsPerEdge * ext.maxCoeff() / mean_edge)
                                          : double(kAutoMinResolution);
    resolution = int(std::clamp(wanted, double(kAutoMinResolution), double(kAutoMaxResolution)));
  }
  res.resolution = resolution;
  const double tau = ext.maxCoeff() / resolution;
  auto cells = [&](double e) { return std::max(1, int(std::ceil(e / tau - 1e-9))); };
  const int core_w = cells(ext.x()), core_h = cells(ext.y());
  m.width = core_w + 2 * o.padding;
  m.height = core_h + 2 * o.padding;
  // Centre the footprint in the core texels.
  const Eigen::Vector2d core_lo =
      lo - 0.5 * (Eigen::Vector2d(core_w * tau, core_h * tau) - ext);
  m.uv_min = core_lo - Eigen::Vector2d::Constant(o.padding * tau);
  m.uv_max = m.uv_min + Eigen::Vector2d(m.width * tau, m.height * tau);
  m.origin = uv.row(res.anchor);
  m.frame = kDisplacementFrame;
  m.source = o.source;
  m.software = o.software;
  const std::size_t N = m.texels();
  m.dx.assign(N, 0.0f);
  m.dy.assign(N, 0.0f);
  m.dz.assign(N, 0.0f);
  m.height_channel.assign(N, 0.0f);
  m.mask.assign(N, 0.0f);
  std::vector<std::uint8_t> filled(N, 0);

  // Rasterize every UV triangle at the texel centres.
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int i0 = F(f, 0), i1 = F(f, 1), i2 = F(f, 2);
    const Eigen::Vector2d a = uv.row(i0), b = uv.row(i1), c = uv.row(i2);
    const double area = uv_area(uv, F, f);
    const double umin = std::min({a.x(), b.x(), c.x()}), umax = std::max({a.x(), b.x(), c.x()});
    const double vmin = std::min({a.y(), b.y(), c.y()}), vmax = std::max({a.y(), b.y(), c.y()});
    const int col0 = std::max(0, int(std::floor((umin - m.uv_min.x()) / tau - 0.5)));
    const int col1 = std::min(m.width - 1, int(std::ceil((umax - m.uv_min.x()) / tau - 0.5)));
    const int row0 = std::max(0, int(std::floor((m.uv_max.y() - vmax) / tau - 0.5)));
    const int row1 = std::min(m.height - 1, int(std::ceil((m.uv_max.y() - vmin) / tau - 0.5)));
    const double eps = -1e-12;
    for (int row = row0; row <= row1; ++row)
      for (int col = col0; col <= col1; ++col) {
        const std::size_t t = std::size_t(row) * m.width + col;
        if (filled[t]) continue;
        const Eigen::Vector2d q(m.uv_min.x() + (col + 0.5) * tau, m.uv_max.y() - (row + 0.5) * tau);
        auto cross = [](const Eigen::Vector2d& p, const Eigen::Vector2d& r) {
          return p.x() * r.y() - p.y() * r.x();
        };
        const double l0 = 0.5 * cross(b - q, c - q) / area;
        const double l1 = 0.5 * cross(c - q, a - q) / area;
        const double l2 = 1.0 - l0 - l1;
        if (l0 < eps || l1 < eps || l2 < eps) continue;
        const Eigen::Vector3d d = l0 * res.frame_displacement.row(i0) +
                                  l1 * res.frame_displacement.row(i1) +
                                  l2 * res.frame_displacement.row(i2);
        m.dx[t] = float(d.x());
        m.dy[t] = float(d.y());
        m.dz[t] = float(d.z());
        m.height_channel[t] = float(d.z());
        m.mask[t] = std::clamp(float(l0 * vmask[i0] + l1 * vmask[i1] + l2 * vmask[i2]), 0.0f, 1.0f);
        filled[t] = 1;
        ++res.covered_texels;
        if (m.mask[t] > 0.0f) ++res.masked_texels;
      }
  }

  // Padding: layer by layer, an empty texel next to filled ones takes their
  // mean displacement (mask stays 0).
  for (int layer = 0; layer < o.padding; ++layer) {
    std::vector<std::size_t> add;
    std::vector<Eigen::Vector4d> val;
    for (int row = 0; row < m.height; ++row)
      for (int col = 0; col < m.width; ++col) {
        const std::size_t t = std::size_t(row) * m.width + col;
        if (filled[t]) continue;
        Eigen::Vector4d s = Eigen::Vector4d::Zero();
        int k = 0;
        const int nb[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
        for (const auto& d : nb) {
          const int cc = col + d[0], rr = row + d[1];
          if (cc < 0 || rr < 0 || cc >= m.width || rr >= m.height) continue;
          const std::size_t u = std::size_t(rr) * m.width + cc;
          if (!filled[u]) continue;
          s += Eigen::Vector4d(m.dx[u], m.dy[u], m.dz[u], m.height_channel[u]);
          ++k;
        }
        if (k > 0) add.push_back(t), val.push_back(s / k);
      }
    for (std::size_t j = 0; j < add.size(); ++j) {
      const std::size_t t = add[j];
      m.dx[t] = float(val[j][0]);
      m.dy[t] = float(val[j][1]);
      m.dz[t] = float(val[j][2]);
      m.height_channel[t] = float(val[j][3]);
      filled[t] = 1;
    }
  }
  res.seconds = t0.seconds();
  return res;
}

MakeMapResult make_displacement_map(const Mesh& patch, const Mesh& thin_plate,
                                    const std::vector<std::uint8_t>& mask,
                                    const MakeMapOptions& options,
                                    const ParameterizeOptions& parameterization) {
  ParameterizeOptions po = parameterization;
  if (po.what == "mesh") po.what = "thin-plate";
  const ParameterizeResult p = parameterize(thin_plate, po);
  return make_displacement_map(patch, thin_plate, p.uv, mask, options);
}

// ---------------------------------------------------------------------------
// Apply
// ---------------------------------------------------------------------------

ApplyMapResult apply_displacement_map(const Mesh& base, const DisplacementMap& map,
                                      const ApplyMapOptions& o) {
  const Timer t0;
  const std::string what = "displacement map apply";
  auto fail = [&](const std::string& m) { throw InvalidInput(what + ": " + m); };
  map.check("displacement map");
  const int nb = int(base.n_vertices());
  if (nb == 0 || base.n_faces() == 0) fail("the base has no vertices or no faces");
  if (o.at_vertex < 0 || o.at_vertex >= nb)
    fail("vertex " + std::to_string(o.at_vertex) + " is out of range (the base has " +
         std::to_string(nb) + " vertices)");
  if (!std::isfinite(o.rotate_deg)) fail("rotation must be finite");
  if (!std::isfinite(o.scale) || !(o.scale > 0.0)) fail("scale must be finite and > 0");
  if (!std::isfinite(o.height_scale)) fail("height scale must be finite");
  if (!(o.mask_threshold >= 0.0 && o.mask_threshold < 1.0))
    fail("mask threshold must be in [0, 1)");
  if (!o.reference.allFinite()) fail("reference direction must be finite");
  if (!std::isfinite(o.region_margin) || o.region_margin < 1.0)
    fail("region margin must be finite and >= 1");
  if (!std::isfinite(o.refine_edge) || o.refine_edge < 0.0)
    fail("refine edge must be 0 (no refinement) or a positive length");
  if (o.max_added_vertices < 0) fail("max_added_vertices must be >= 0");
  if (!(o.refine_tolerance >= 0.0 && o.refine_tolerance < 1.0))
    fail("refine tolerance must be in [0, 1)");
  const ConstPointsMap B = points(base);
  if (!all_finite(B)) fail("the base has non-finite coordinates");

  ApplyMapResult res;
  auto& diag = res.diagnostics;
  const double tau = map.texel_size();
  const double world = map.uv_to_world * o.scale;  // world length per map UV unit

  // Radius: farthest masked texel corner from the origin.
  double rmax = 0.0;
  for (int row = 0; row < map.height; ++row)
    for (int col = 0; col < map.width; ++col) {
      if (!(map.mask[std::size_t(row) * map.width + col] > o.mask_threshold)) continue;
      ++diag.masked_texels;
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector2d corner(map.uv_min.x() + (col + (k & 1)) * tau,
                                     map.uv_max.y() - (row + (k >> 1)) * tau);
        rmax = std::max(rmax, (corner - map.origin).norm());
      }
    }
  if (diag.masked_texels == 0)
    fail("the map has no texel with mask > " + std::to_string(o.mask_threshold) +
         " (nothing to apply)");

  Timer tr;
  RegionOptions ro;
  ro.method = RegionMethod::Geodesic;
  ro.radius = o.region_margin * rmax * world + 2.0 * mean_edge_length(base);
  diag.region_radius = ro.radius;
  // A ball that reaches every vertex of an open base is the whole base
  // (extract_region refuses a selection of every face).
  Region region;
  {
    const std::vector<double> dist = edge_geodesic_distance(base, {o.at_vertex}, ro.radius);
    const bool all = std::all_of(dist.begin(), dist.end(), [&](double d) { return d <= ro.radius; });
    bool open = false;
    for (auto h : base.halfedges())
      if (base.is_boundary(h)) {
        open = true;
        break;
      }
    if (all && open) {
      region.mesh = base;
      region.base_vertex.resize(base.n_vertices());
      region.base_face.resize(base.n_faces());
      for (std::size_t i = 0; i < region.base_vertex.size(); ++i) region.base_vertex[i] = int(i);
      for (std::size_t f = 0; f < region.base_face.size(); ++f) region.base_face[f] = int(f);
      region.touches_base_boundary = true;
    } else {
      region = extract_region(base, {o.at_vertex}, ro);
    }
  }
  diag.region_vertices = int(region.mesh.n_vertices());
  diag.region_faces = int(region.mesh.n_faces());
  int anchor = -1;
  for (std::size_t i = 0; i < region.base_vertex.size(); ++i)
    if (region.base_vertex[i] == o.at_vertex) anchor = int(i);
  if (anchor < 0)
    throw TopologyError(what + ": the region around vertex " + std::to_string(o.at_vertex) +
                        " does not contain it (is the vertex isolated?)");
  diag.seconds_region = tr.seconds();

  tr.restart();
  ParameterizeOptions po = o.parameterization;
  if (po.what == "mesh") po.what = "base region";
  const ParameterizeResult p = parameterize(region.mesh, po);
  diag.parameterization = p.report;
  diag.distortion = p.distortion;
  diag.seconds_parameterize = tr.seconds();

  tr.restart();
  // Rotate the region's UV: reference at the anchor along +u, then the
  // user's rotation (the map turns CCW by rotate_deg, so the UV turns back).
  MatX2 uv = p.uv;
  const Eigen::Index nr = uv.rows();
  double beta = o.rotate_deg * M_PI / 180.0;
  {
    const TangentFrames fr = tangent_frames(region.mesh, uv);
    const Eigen::Vector3d r = tangent_reference(o.reference, fr.n.row(anchor).transpose());
    if (r.squaredNorm() > 0.0) beta += frame_angle(r, fr.tu.row(anchor), fr.tv.row(anchor));
  }
  diag.rotation_deg = beta * 180.0 / M_PI;
  const Eigen::Vector2d a = uv.row(anchor);
  const Eigen::Matrix2d R = rotation(-beta);
  for (Eigen::Index i = 0; i < nr; ++i)
    uv.row(i) = (R * (uv.row(i).transpose() - a) / world + map.origin).transpose();
  const TangentFrames fr = tangent_frames(region.mesh, uv);

  // Per base vertex: UV and frame (region vertices only).
  struct Frame {
    Eigen::Vector3d tu, tv, n;
  };
  const Eigen::Vector2d nan2 = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<Eigen::Vector2d> vuv(static_cast<size_t>(nb), nan2);
  std::vector<Frame> vframe(static_cast<size_t>(nb));
  std::vector<char> in_region(static_cast<size_t>(nb), 0);
  for (Eigen::Index i = 0; i < nr; ++i) {
    const auto bv = static_cast<size_t>(region.base_vertex[static_cast<size_t>(i)]);
    vuv[bv] = uv.row(i).transpose();
    vframe[bv] = {fr.tu.row(i).transpose(), fr.tv.row(i).transpose(), fr.n.row(i).transpose()};
    in_region[bv] = 1;
  }
  const double s = o.scale * o.height_scale;
  auto displacement = [&](const DisplacementSample& smp, const Frame& f) {
    Eigen::Vector3d d;
    if (o.mode == DisplacementMode::Vector)
      d = smp.d.x() * f.tu + smp.d.y() * f.tv + smp.d.z() * f.n;
    else
      d = smp.height * f.n;
    return Eigen::Vector3d(d * s);
  };
  // The displacement at a UV point in a frame; zero outside the mask.
  auto displacement_at = [&](const Eigen::Vector2d& q, const Frame& f) {
    const DisplacementSample smp = sample_displacement_map(map, q);
    if (!smp.inside || !(smp.mask > o.mask_threshold)) return Eigen::Vector3d(Eigen::Vector3d::Zero());
    return displacement(smp, f);
  };
  auto mean_frame = [](const Frame& a, const Frame& b) {
    Frame f{a.tu + b.tu, a.tv + b.tv, (a.n + b.n).normalized()};
    f.tu = (f.tu - f.tu.dot(f.n) * f.n).normalized();
    f.tv = f.n.cross(f.tu);
    return f;
  };
  // Per vertex: the displacement it gets (sampled once, on first use);
  // state 0 not sampled yet, 1 outside the map or the mask, 2 displaced.
  std::vector<Eigen::Vector3d> vdisp(static_cast<size_t>(nb), Eigen::Vector3d::Zero());
  std::vector<char> vstate(static_cast<size_t>(nb), 0);
  auto vertex_displacement = [&](size_t v) -> const Eigen::Vector3d& {
    if (vstate[v] == 0) {
      const DisplacementSample smp = sample_displacement_map(map, vuv[v]);
      const bool on = smp.inside && smp.mask > o.mask_threshold;
      vstate[v] = on ? 2 : 1;
      if (on) vdisp[v] = displacement(smp, vframe[v]);
    }
    return vdisp[v];
  };
  Mesh work = base;
  if (o.refine_edge > 0.0) {
    // Masked texels as a summed-area table: "any masked texel under this UV
    // box" in O(1).
    const int W = map.width, H = map.height;
    std::vector<int> sat(static_cast<size_t>(W + 1) * (H + 1), 0);
    for (int row = 0; row < H; ++row)
      for (int col = 0; col < W; ++col)
        sat[size_t(row + 1) * (W + 1) + col + 1] =
            (map.mask[size_t(row) * W + col] > o.mask_threshold ? 1 : 0) +
            sat[size_t(row) * (W + 1) + col + 1] + sat[size_t(row + 1) * (W + 1) + col] -
            sat[size_t(row) * (W + 1) + col];
    auto masked_under = [&](const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
      auto index = [](double x, int count) {
        return int(std::clamp(std::floor(x), -1.0, double(count)));
      };
      const int c0 = std::max(0, index((lo.x() - map.uv_min.x()) / tau, W));
      const int c1 = std::min(W - 1, index((hi.x() - map.uv_min.x()) / tau, W));
      const int r0 = std::max(0, index((map.uv_max.y() - hi.y()) / tau, H));
      const int r1 = std::min(H - 1, index((map.uv_max.y() - lo.y()) / tau, H));
      if (c0 > c1 || r0 > r1) return false;
      return sat[size_t(r1 + 1) * (W + 1) + c1 + 1] - sat[size_t(r0) * (W + 1) + c1 + 1] -
                 sat[size_t(r1 + 1) * (W + 1) + c0] + sat[size_t(r0) * (W + 1) + c0] >
             0;
    };
    std::vector<char> region_face(work.n_faces(), 0);
    for (int g : region.base_face) region_face[static_cast<size_t>(g)] = 1;
    auto selected = [&](FH f) {
      if (!region_face[static_cast<size_t>(f.idx())]) return false;
      Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY), hi = -lo;
      for (auto v : work.fv_range(f)) {
        const Eigen::Vector2d& q = vuv[static_cast<size_t>(v.idx())];
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
      }
      return lo.allFinite() && hi.allFinite() && masked_under(lo, hi);
    };
    // Estimate for uniform refinement (refine_tolerance 0): edges ≤ e leave
    // triangles of about e²/4, so about 2·A/e² vertices over the masked area
    // A (world units). Adaptive refinement adds fewer; the cap is enforced
    // while splitting.
    const double masked_area = diag.masked_texels * (tau * world) * (tau * world);
    const double estimate = 2.0 * masked_area / (o.refine_edge * o.refine_edge);
    auto too_many = [&](const std::string& how) {
      fail("refine edge " + std::to_string(o.refine_edge) + " would add " + how +
           " vertices, more than max_added_vertices " + std::to_string(o.max_added_vertices) +
           "; use a longer refine edge (the map's texel is " + std::to_string(tau * world) + ")");
    };
    if (o.refine_tolerance == 0.0 && estimate > static_cast<double>(o.max_added_vertices))
      too_many("about " + std::to_string(static_cast<long long>(estimate)));
    // The map's largest displacement, for the adaptive test.
    double height = 0.0;
    for (std::size_t t = 0; t < map.texels(); ++t)
      if (map.mask[t] > o.mask_threshold)
        height = std::max(height, o.mode == DisplacementMode::Vector
                                      ? double(Eigen::Vector3f(map.dx[t], map.dy[t], map.dz[t]).norm())
                                      : std::abs(double(map.height_channel[t])));
    height *= std::abs(s);
    const double tolerance = o.refine_tolerance * height;
    // Adaptive: a face under the mask is refined when it is too long to
    // judge by a few samples, or when the map's displacement at its edge
    // midpoints or centroid leaves the linear interpolation of its corners'.
    auto needs_detail = [&](FH f) {
      if (height == 0.0) return false;  // a map that displaces nothing
      if (tolerance <= 0.0) return true;
      VH v[3];
      int k = 0;
      for (auto vh : work.fv_range(f)) v[k++] = vh;
      Eigen::Vector3d d[3];
      for (int i = 0; i < 3; ++i) {
        if ((work.point(v[i]) - work.point(v[(i + 1) % 3])).norm() > 8.0 * o.refine_edge) return true;
        d[i] = vertex_displacement(static_cast<size_t>(v[i].idx()));
      }
      for (int i = 0; i < 3; ++i) {
        const auto a = static_cast<size_t>(v[i].idx()), b = static_cast<size_t>(v[(i + 1) % 3].idx());
        const Eigen::Vector3d mid = displacement_at(0.5 * (vuv[a] + vuv[b]), mean_frame(vframe[a], vframe[b]));
        if ((mid - 0.5 * (d[i] + d[(i + 1) % 3])).norm() > tolerance) return true;
      }
      const auto a = static_cast<size_t>(v[0].idx()), b = static_cast<size_t>(v[1].idx()),
                 c = static_cast<size_t>(v[2].idx());
      const Eigen::Vector3d centre = displacement_at(
          (vuv[a] + vuv[b] + vuv[c]) / 3.0, mean_frame(mean_frame(vframe[a], vframe[b]), vframe[c]));
      return (centre - (d[0] + d[1] + d[2]) / 3.0).norm() > tolerance;
    };
    auto refined = [&](FH f) { return selected(f) && needs_detail(f); };
    const std::size_t faces_before = work.n_faces();
    const BisectResult b = bisect_long_edges(
        work, o.refine_edge, o.max_added_vertices, refined, [&](const EdgeSplit& split) {
          const auto a = static_cast<size_t>(split.a.idx()), c = static_cast<size_t>(split.b.idx());
          vuv.push_back(0.5 * (vuv[a] + vuv[c]));
          vframe.push_back(mean_frame(vframe[a], vframe[c]));
          in_region.push_back(in_region[a] && in_region[c]);
          vdisp.emplace_back(Eigen::Vector3d::Zero());
          vstate.push_back(0);
          char side[2];
          for (int k = 0; k < 2; ++k)
            side[k] = split.faces[k].is_valid() ? region_face[static_cast<size_t>(split.faces[k].idx())] : 0;
          region_face.resize(work.n_faces(), 0);
          for (size_t k = 0; k < split.around.size(); ++k)
            region_face[static_cast<size_t>(split.around[k].idx())] = side[split.side[k]];
        });
    if (b.limit_reached) too_many("at least " + std::to_string(b.vertices_added + 1));
    diag.vertices_added = b.vertices_added;
    diag.faces_added = static_cast<int>(work.n_faces() - faces_before);
  }

  // Displace.
  MatX3 out = points(work);
  for (Eigen::Index v = 0; v < out.rows(); ++v) {
    if (!in_region[static_cast<size_t>(v)]) continue;
    const Eigen::Vector3d& d = vertex_displacement(static_cast<size_t>(v));
    if (vstate[static_cast<size_t>(v)] != 2) continue;
    out.row(v) += d.transpose();
    res.displaced.push_back(static_cast<int>(v));
    diag.max_displacement = std::max(diag.max_displacement, d.norm());
  }
  diag.displaced_vertices = int(res.displaced.size());

  if (!out.allFinite())
    throw InvalidInput(what + ": the displaced base has non-finite coordinates");
  res.mesh = with_points(work, out);

  // Coverage: every masked texel centre should fall on a region triangle.
  // Deviation: the map's own surface at those centres (on the base as
  // given, frames interpolated) against the result's surface.
  const MatX3i RF = faces(region.mesh);
  const TriangleLocator2 loc(uv, RF);
  const MatX3 RB = points(region.mesh);
  const SurfaceTree result_tree(res.mesh);
  double sum_sq = 0.0;
  long samples = 0;
  for (int row = 0; row < map.height; ++row)
    for (int col = 0; col < map.width; ++col) {
      if (!(map.mask[std::size_t(row) * map.width + col] > o.mask_threshold)) continue;
      const Eigen::Vector2d q(map.uv_min.x() + (col + 0.5) * tau, map.uv_max.y() - (row + 0.5) * tau);
      const auto l = loc.locate(q, 1e-9 * tau);
      if (l.face < 0) {
        ++diag.uncovered_texels;
        continue;
      }
      const DisplacementSample smp = sample_displacement_map(map, q);
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
      Frame f{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
      for (int k = 0; k < 3; ++k) {
        const Eigen::Index i = RF(l.face, k);
        x += l.bary[k] * RB.row(i).transpose();
        f.tu += l.bary[k] * fr.tu.row(i).transpose();
        f.n += l.bary[k] * fr.n.row(i).transpose();
      }
      f.n.normalize();
      f.tu = (f.tu - f.tu.dot(f.n) * f.n).normalized();
      f.tv = f.n.cross(f.tu);
      const Eigen::Vector3d d = displacement(smp, f);
      diag.map_height = std::max(diag.map_height, d.norm());
      const double dist = std::sqrt(result_tree.squared_distance(x + d));
      diag.deviation_max = std::max(diag.deviation_max, dist);
      sum_sq += dist * dist;
      ++samples;
    }
  if (samples > 0) diag.deviation_rms = std::sqrt(sum_sq / double(samples));
  if (diag.map_height > 0.0) diag.deviation_max_relative = diag.deviation_max / diag.map_height;
  if (diag.uncovered_texels > 0) {
    std::ostringstream w;
    w << diag.uncovered_texels << " of " << diag.masked_texels
      << " masked texels fall outside the base region (radius " << diag.region_radius
      << "): the base ends there (boundary) or the region is too curved to flatten without "
         "distortion; that part of the feature is not applied";
    res.warnings.push_back(w.str());
  }
  diag.seconds_sample = tr.seconds();
  diag.seconds_total = t0.seconds();
  return res;
}

}  // namespace blend

namespace blend {

double refine_edge_for(const DisplacementMap& map, double scale, double texels) {
  if (!std::isfinite(scale) || !(scale > 0.0) || !std::isfinite(texels) || !(texels > 0.0))
    throw InvalidInput("refine edge: scale and texels must be positive and finite");
  return texels * map.texel_size() * map.uv_to_world * scale;
}

}  // namespace blend
