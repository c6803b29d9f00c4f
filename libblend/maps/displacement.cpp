#include "libblend/maps/displacement.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <sstream>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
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

  // Displace.
  MatX3 out = B;
  const double s = o.scale * o.height_scale;
  for (Eigen::Index i = 0; i < nr; ++i) {
    const DisplacementSample smp = sample_displacement_map(map, uv.row(i).transpose());
    if (!smp.inside || !(smp.mask > o.mask_threshold)) continue;
    Eigen::Vector3d d;
    if (o.mode == DisplacementMode::Vector)
      d = smp.d.x() * fr.tu.row(i) + smp.d.y() * fr.tv.row(i) + smp.d.z() * fr.n.row(i);
    else
      d = smp.height * fr.n.row(i).transpose();
    d *= s;
    const int bv = region.base_vertex[i];
    out.row(bv) += d.transpose();
    res.displaced.push_back(bv);
    diag.max_displacement = std::max(diag.max_displacement, d.norm());
  }
  std::sort(res.displaced.begin(), res.displaced.end());
  diag.displaced_vertices = int(res.displaced.size());

  // Coverage: every masked texel centre should fall on a region triangle.
  const MatX3i RF = faces(region.mesh);
  const TriangleLocator2 loc(uv, RF);
  for (int row = 0; row < map.height; ++row)
    for (int col = 0; col < map.width; ++col) {
      if (!(map.mask[std::size_t(row) * map.width + col] > o.mask_threshold)) continue;
      const Eigen::Vector2d q(map.uv_min.x() + (col + 0.5) * tau, map.uv_max.y() - (row + 0.5) * tau);
      if (loc.locate(q, 1e-9 * tau).face < 0) ++diag.uncovered_texels;
    }
  if (diag.uncovered_texels > 0) {
    std::ostringstream w;
    w << diag.uncovered_texels << " of " << diag.masked_texels
      << " masked texels fall outside the base region (radius " << diag.region_radius
      << "): the base ends there (boundary) or the region is too curved to flatten without "
         "distortion; that part of the feature is not applied";
    res.warnings.push_back(w.str());
  }
  if (!out.allFinite())
    throw InvalidInput(what + ": the displaced base has non-finite coordinates");
  res.mesh = with_points(base, out);
  diag.seconds_sample = tr.seconds();
  diag.seconds_total = t0.seconds();
  return res;
}

}  // namespace blend
