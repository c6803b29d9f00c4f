// Software z-buffer rasterizer and PNG files; see render/render.h.
#include "render/render.h"

#include "libblend/core/geometry.h"

#include <png.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include "io/atomic_file.h"
#include "libblend/core/errors.h"

namespace blend::io {

namespace {

constexpr int kMinSize = 16;
constexpr int kMaxSize = 16384;
constexpr int kMaxSupersample = 8;
constexpr double kPi = 3.14159265358979323846;
/// Vertical field of view of the perspective camera (degrees).
constexpr double kFovDeg = 30.0;
constexpr double kAmbient = 0.25;
/// Samples buffered at once: larger images are rendered in horizontal bands.
constexpr long long kBandSamples = 1LL << 21;
constexpr long long kMaxPngPixels = 1LL << 28;
const Rgb kNanGrey{128, 128, 128};
const Rgb kUnlabelled{160, 160, 160};
const Rgb kWire{35, 35, 40};

// ---- colour maps -------------------------------------------------------------

struct Stop {
  double t;
  std::uint8_t r, g, b;
};

// Control points sampled from the published viridis and magma maps (van der
// Walt & Smith, CC0) at the positions given; linear interpolation between them.
constexpr Stop kViridis[] = {
    {0.0, 68, 1, 84},        {0.1, 72, 36, 117},      {1.0 / 6, 68, 57, 131},
    {0.2, 65, 68, 135},      {0.25, 59, 82, 139},     {0.3, 53, 95, 141},
    {1.0 / 3, 49, 104, 142}, {0.4, 42, 120, 142},     {0.5, 33, 145, 140},
    {0.6, 34, 168, 132},     {2.0 / 3, 53, 183, 121}, {0.7, 68, 191, 112},
    {0.75, 94, 201, 98},     {0.8, 122, 209, 81},     {5.0 / 6, 144, 215, 67},
    {0.9, 189, 223, 38},     {1.0, 253, 231, 37}};
constexpr Stop kMagma[] = {
    {0.0, 0, 0, 4},          {0.1, 20, 14, 54},       {0.2, 59, 15, 112},
    {0.25, 81, 18, 124},     {0.3, 100, 26, 128},     {0.4, 140, 41, 129},
    {0.5, 183, 55, 121},     {0.6, 222, 73, 104},     {0.7, 247, 112, 92},
    {0.75, 252, 137, 97},    {0.8, 254, 159, 109},    {0.9, 254, 207, 146},
    {1.0, 252, 253, 191}};
// Moreland's diverging blue-grey-red map (approximation by 9 points).
constexpr Stop kCoolwarm[] = {
    {0.0, 59, 76, 192},     {0.125, 98, 130, 234}, {0.25, 141, 176, 254},
    {0.375, 184, 208, 249}, {0.5, 221, 221, 221},  {0.625, 245, 196, 173},
    {0.75, 244, 154, 123},  {0.875, 222, 96, 77},  {1.0, 180, 4, 38}};
constexpr Stop kGray[] = {{0.0, 0, 0, 0}, {1.0, 255, 255, 255}};

struct Table {
  const Stop* stops = nullptr;
  int n = 0;
};

Table table(const std::string& name) {
  if (name == "viridis") return {kViridis, static_cast<int>(std::size(kViridis))};
  if (name == "magma") return {kMagma, static_cast<int>(std::size(kMagma))};
  if (name == "coolwarm") return {kCoolwarm, static_cast<int>(std::size(kCoolwarm))};
  if (name == "gray" || name == "grey") return {kGray, static_cast<int>(std::size(kGray))};
  throw InvalidInput("unknown colour map '" + name +
                     "': use one of viridis, magma, coolwarm, gray");
}

std::uint8_t to_byte(double v) {
  return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

Rgb lookup(const Table& tab, double t) {
  if (std::isnan(t)) return kNanGrey;
  t = std::clamp(t, 0.0, 1.0);
  int i = 0;
  while (i + 2 < tab.n && t > tab.stops[i + 1].t) ++i;
  const Stop& a = tab.stops[i];
  const Stop& b = tab.stops[i + 1];
  const double s = std::clamp((t - a.t) / (b.t - a.t), 0.0, 1.0);
  return {to_byte(a.r + s * (b.r - a.r)), to_byte(a.g + s * (b.g - a.g)),
          to_byte(a.b + s * (b.b - a.b))};
}

/// 1024-entry lookup table of a colour map (per-sample evaluation).
std::vector<Rgb> lut(const Table& tab) {
  std::vector<Rgb> out(1024);
  for (int i = 0; i < 1024; ++i) out[i] = lookup(tab, i / 1023.0);
  return out;
}

Rgb hsv(double h, double s, double v) {
  h = (h - std::floor(h)) * 6.0;
  const int k = std::min(static_cast<int>(h), 5);
  const double f = h - k;
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = 0, g = 0, b = 0;
  switch (k) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  return {to_byte(255 * r), to_byte(255 * g), to_byte(255 * b)};
}

// ---- camera ------------------------------------------------------------------

struct Camera {
  Eigen::Vector3d d, r, u;  ///< towards the camera, image right, image up
  Eigen::Vector3d center;   ///< look-at point
  Eigen::Vector3d eye;      ///< perspective only
  bool perspective = false;
  double scale = 1;  ///< orthographic: samples per world unit; perspective: focal length in samples
  double cx = 0, cy = 0;  ///< image position (samples) of the centre
};

struct ScreenVertex {
  double x, y;   ///< sample coordinates (x right, y down)
  double key;    ///< depth key, linear in screen space, smaller is nearer
  double invw;   ///< 1 (orthographic) or 1 / view depth (perspective)
  bool valid;    ///< in front of the perspective camera
};

void check_finite(double v, const char* what) {
  if (!std::isfinite(v)) throw InvalidInput(std::string("render: ") + what + " is not finite");
}

Camera make_camera(const std::vector<RenderItem>& items, const RenderOptions& o) {
  const View& v = o.view;
  const double az = v.azimuth_deg * kPi / 180, el = v.elevation_deg * kPi / 180;
  Camera c;
  c.d = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  c.r = Eigen::Vector3d(-std::sin(az), std::cos(az), 0.0);
  c.u = c.d.cross(c.r);
  c.perspective = v.perspective;
  const double ss = o.supersample;
  const double W = o.width, H = o.height;
  c.cx = W * ss / 2;
  c.cy = H * ss / 2;
  const double inner = std::min(W * (1 - 2 * v.margin), H * (1 - 2 * v.margin));
  const double focal = (H / 2) / std::tan(kFovDeg * kPi / 360);  // output pixels

  if (!v.automatic_framing) {
    c.center = v.center;
    if (!v.perspective) {
      c.scale = inner / v.extent * ss;
    } else {
      const double alpha = std::atan((inner / 2) / focal);
      c.eye = c.center + c.d * ((v.extent / 2) / std::sin(alpha));
      c.scale = focal * ss;
    }
    return c;
  }

  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  double rmin = std::numeric_limits<double>::infinity(), rmax = -rmin, umin = rmin, umax = -rmin;
  for (const auto& item : items) {
    for (const auto& vh : item.mesh->vertices()) {
      const auto& p = item.mesh->point(vh);
      const Eigen::Vector3d q(p[0], p[1], p[2]);
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
      const double pr = q.dot(c.r), pu = q.dot(c.u);
      rmin = std::min(rmin, pr), rmax = std::max(rmax, pr);
      umin = std::min(umin, pu), umax = std::max(umax, pu);
    }
  }
  const Eigen::Vector3d box_center = (lo + hi) / 2;
  if (!v.perspective) {
    // Centre the projected extent; the depth coordinate of the centre is that of the box.
    c.center = box_center + c.r * ((rmin + rmax) / 2 - box_center.dot(c.r)) +
               c.u * ((umin + umax) / 2 - box_center.dot(c.u));
    const double ex = rmax - rmin, ey = umax - umin;
    double s = std::numeric_limits<double>::infinity();
    if (ex > 0) s = std::min(s, W * (1 - 2 * v.margin) / ex);
    if (ey > 0) s = std::min(s, H * (1 - 2 * v.margin) / ey);
    if (!std::isfinite(s)) s = 1;  // a single point
    c.scale = s * ss;
    return c;
  }
  double radius = 0;
  for (const auto& item : items)
    for (const auto& vh : item.mesh->vertices()) {
      const auto& p = item.mesh->point(vh);
      radius = std::max(radius, (Eigen::Vector3d(p[0], p[1], p[2]) - box_center).norm());
    }
  if (!(radius > 0)) radius = 1;
  c.center = box_center;
  const double alpha = std::atan((inner / 2) / focal);
  c.eye = c.center + c.d * (radius / std::sin(alpha));
  // Zoom and shift the image so that the projected vertices (all in front of
  // the camera, outside the bounding sphere) span the margins like the
  // orthographic framing does.
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (const auto& item : items)
    for (const auto& vh : item.mesh->vertices()) {
      const auto& p = item.mesh->point(vh);
      const Eigen::Vector3d e = Eigen::Vector3d(p[0], p[1], p[2]) - c.eye;
      const double z = -e.dot(c.d);
      const double x = e.dot(c.r) / z, y = e.dot(c.u) / z;
      xmin = std::min(xmin, x), xmax = std::max(xmax, x);
      ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    }
  double s = std::numeric_limits<double>::infinity();
  if (xmax > xmin) s = std::min(s, W * (1 - 2 * v.margin) / (xmax - xmin));
  if (ymax > ymin) s = std::min(s, H * (1 - 2 * v.margin) / (ymax - ymin));
  if (!std::isfinite(s)) s = focal;
  c.scale = s * ss;
  c.cx = (W / 2 - s * (xmin + xmax) / 2) * ss;
  c.cy = (H / 2 + s * (ymin + ymax) / 2) * ss;
  return c;
}

ScreenVertex project(const Camera& c, const Mesh::Point& p) {
  const Eigen::Vector3d q(p[0], p[1], p[2]);
  if (!c.perspective) {
    const Eigen::Vector3d e = q - c.center;
    return {c.cx + c.scale * e.dot(c.r), c.cy - c.scale * e.dot(c.u), -e.dot(c.d), 1.0, true};
  }
  const Eigen::Vector3d e = q - c.eye;
  const double z = -e.dot(c.d);  // distance in front of the camera
  if (!(z > 1e-9)) return {0, 0, 0, 0, false};
  const double iz = 1.0 / z;
  return {c.cx + c.scale * e.dot(c.r) * iz, c.cy - c.scale * e.dot(c.u) * iz, -iz, iz, true};
}

// ---- rasterization -----------------------------------------------------------

/// Per sample of the current band: nearest depth key, triangle and its
/// screen-space barycentrics (of vertices 1 and 2).
struct Band {
  int y0 = 0, rows = 0, width = 0;
  std::vector<double> depth;
  std::vector<std::uint32_t> tri;  ///< global triangle id + 1; 0 = background
  std::vector<float> b1, b2;
};

/// Edge function of the directed edge a→b at p, evaluated in a canonical
/// vertex order so that the two triangles sharing an edge get exactly
/// opposite values (no cracks, no double coverage).
inline double edge(const ScreenVertex& a, const ScreenVertex& b, double px, double py) {
  const bool swap = (b.x < a.x) || (b.x == a.x && b.y < a.y);
  const ScreenVertex& s = swap ? b : a;
  const ScreenVertex& t = swap ? a : b;
  const double e = (t.x - s.x) * (py - s.y) - (t.y - s.y) * (px - s.x);
  return swap ? -e : e;
}

/// Tie rule for a sample exactly on the edge a→b: exactly one of a→b and
/// b→a owns it.
inline bool owns(const ScreenVertex& a, const ScreenVertex& b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  return dy > 0 || (dy == 0 && dx < 0);
}

inline bool inside(double e, bool own) { return e > 0 || (e == 0 && own); }

void rasterize(Band& band, const ScreenVertex& v0, const ScreenVertex& v1i,
               const ScreenVertex& v2i, std::uint32_t id) {
  if (!v0.valid || !v1i.valid || !v2i.valid) return;
  double area = edge(v0, v1i, v2i.x, v2i.y);
  if (area == 0 || !std::isfinite(area)) return;
  // Orient so that the inside is where all edge functions are positive.
  const bool flip = area < 0;
  const ScreenVertex& v1 = flip ? v2i : v1i;
  const ScreenVertex& v2 = flip ? v1i : v2i;
  if (flip) area = -area;
  const double xmin = std::min({v0.x, v1.x, v2.x}), xmax = std::max({v0.x, v1.x, v2.x});
  const double ymin = std::min({v0.y, v1.y, v2.y}), ymax = std::max({v0.y, v1.y, v2.y});
  // Samples at pixel centres (i + 0.5, j + 0.5); clamp before converting so
  // that far-away vertices cannot overflow the integer range.
  const double wl = -1.0, wh = band.width + 1.0;
  const double hl = band.y0 - 1.0, hh = band.y0 + band.rows + 1.0;
  const int i0 = std::max(0, static_cast<int>(std::ceil(std::clamp(xmin - 0.5, wl, wh))));
  const int i1 = std::min(band.width - 1, static_cast<int>(std::floor(std::clamp(xmax - 0.5, wl, wh))));
  const int j0 = std::max(band.y0, static_cast<int>(std::ceil(std::clamp(ymin - 0.5, hl, hh))));
  const int j1 = std::min(band.y0 + band.rows - 1,
                          static_cast<int>(std::floor(std::clamp(ymax - 0.5, hl, hh))));
  if (i0 > i1 || j0 > j1) return;
  const bool own0 = owns(v1, v2), own1 = owns(v2, v0), own2 = owns(v0, v1);
  const double inv_area = 1.0 / area;
  for (int j = j0; j <= j1; ++j) {
    const double py = j + 0.5;
    const std::size_t row = static_cast<std::size_t>(j - band.y0) * band.width;
    for (int i = i0; i <= i1; ++i) {
      const double px = i + 0.5;
      const double w0 = edge(v1, v2, px, py);
      if (!inside(w0, own0)) continue;
      const double w1 = edge(v2, v0, px, py);
      if (!inside(w1, own1)) continue;
      const double w2 = edge(v0, v1, px, py);
      if (!inside(w2, own2)) continue;
      const double b1 = w1 * inv_area, b2 = w2 * inv_area;
      const double key = v0.key + b1 * (v1.key - v0.key) + b2 * (v2.key - v0.key);
      const std::size_t k = row + i;
      if (key < band.depth[k]) {
        band.depth[k] = key;
        band.tri[k] = id;
        // Barycentrics relative to the triangle's original vertex order.
        band.b1[k] = static_cast<float>(flip ? b2 : b1);
        band.b2[k] = static_cast<float>(flip ? b1 : b2);
      }
    }
  }
}

struct PreparedItem {
  const RenderItem* item = nullptr;
  MatX3i F;
  std::vector<ScreenVertex> screen;
  std::vector<Eigen::Vector3d> normal;  ///< unit face normals (zero for degenerate faces)
  MatX3 vertex_normal;                  ///< smooth shading: unit vertex normals
  std::uint32_t first = 0;              ///< global id of face 0
};

void validate(const std::vector<RenderItem>& items, const RenderOptions& o) {
  if (items.empty()) throw InvalidInput("render: no items to draw (the item list is empty)");
  for (int dim : {o.width, o.height})
    if (dim < kMinSize || dim > kMaxSize)
      throw InvalidInput("render: image size " + std::to_string(o.width) + "x" +
                         std::to_string(o.height) + " is out of range; width and height must be in [" +
                         std::to_string(kMinSize) + ", " + std::to_string(kMaxSize) + "]");
  if (o.supersample < 1 || o.supersample > kMaxSupersample)
    throw InvalidInput("render: supersample " + std::to_string(o.supersample) +
                       " is out of range [1, 8]");
  table(o.colormap);
  const View& v = o.view;
  check_finite(v.azimuth_deg, "view azimuth");
  check_finite(v.elevation_deg, "view elevation");
  if (!(v.margin >= 0 && v.margin <= 0.45))
    throw InvalidInput("render: view margin " + std::to_string(v.margin) +
                       " is out of range [0, 0.45]");
  if (!v.automatic_framing) {
    if (!v.center.allFinite()) throw InvalidInput("render: view center is not finite");
    if (!(v.extent > 0) || !std::isfinite(v.extent))
      throw InvalidInput("render: view extent must be positive and finite (got " +
                         std::to_string(v.extent) + ")");
  }
  const bool has_min = !std::isnan(o.scalar_min), has_max = !std::isnan(o.scalar_max);
  if ((has_min && !std::isfinite(o.scalar_min)) || (has_max && !std::isfinite(o.scalar_max)))
    throw InvalidInput("render: scalar_min / scalar_max must be finite or NaN (from the data)");
  if (has_min && has_max && !(o.scalar_min < o.scalar_max))
    throw InvalidInput("render: scalar_min (" + std::to_string(o.scalar_min) +
                       ") must be smaller than scalar_max (" + std::to_string(o.scalar_max) + ")");
  std::size_t total_faces = 0;
  for (std::size_t k = 0; k < items.size(); ++k) {
    const auto& it = items[k];
    const std::string name = "render: item " + std::to_string(k);
    if (!it.mesh) throw InvalidInput(name + " has no mesh (null pointer)");
    const Mesh& m = *it.mesh;
    if (m.n_faces() == 0) throw InvalidInput(name + ": the mesh has no faces; nothing to draw");
    if (m.has_vertex_status() || m.has_face_status()) {
      for (const auto& f : m.all_faces())
        if (m.status(f).deleted())
          throw InvalidInput(name + ": the mesh has deleted faces; call garbage_collection() first");
    }
    for (const auto& vh : m.vertices()) {
      const auto& p = m.point(vh);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
        throw InvalidInput(name + ": vertex " + std::to_string(vh.idx()) +
                           " has a non-finite coordinate");
    }
    if (!it.scalar.empty() && it.scalar.size() != m.n_vertices())
      throw InvalidInput(name + ": scalar has " + std::to_string(it.scalar.size()) +
                         " values but the mesh has " + std::to_string(m.n_vertices()) +
                         " vertices (one value per vertex)");
    if (!it.vertex_colors.empty() && it.vertex_colors.size() != m.n_vertices())
      throw InvalidInput(name + ": vertex_colors has " + std::to_string(it.vertex_colors.size()) +
                         " entries but the mesh has " + std::to_string(m.n_vertices()) +
                         " vertices");
    if (!it.face_colors.empty() && it.face_colors.size() != m.n_faces())
      throw InvalidInput(name + ": face_colors has " + std::to_string(it.face_colors.size()) +
                         " entries but the mesh has " + std::to_string(m.n_faces()) + " faces");
    total_faces += m.n_faces();
  }
  if (total_faces >= 0xffffffffu) throw InvalidInput("render: too many faces (>= 2^32)");
}

Rgb shade(Rgb base, double f) {
  return {to_byte(base.r * f), to_byte(base.g * f), to_byte(base.b * f)};
}

Rgb mix(Rgb a, Rgb b, double s) {  // (1-s) a + s b
  return {to_byte(a.r + s * (b.r - a.r)), to_byte(a.g + s * (b.g - a.g)),
          to_byte(a.b + s * (b.b - a.b))};
}

void draw_colorbar(Image& img, const Table& tab) {
  const int bw = std::max(6, img.width / 40);
  const int bh = std::max(8, static_cast<int>(img.height * 0.7));
  const int x1 = img.width - std::max(3, img.width / 50);  // exclusive
  const int x0 = std::max(0, x1 - bw);
  const int y0 = (img.height - bh) / 2, y1 = y0 + bh;  // exclusive
  for (int y = y0 - 1; y <= y1; ++y)
    for (int x = x0 - 1; x <= x1; ++x) {
      if (x < 0 || y < 0 || x >= img.width || y >= img.height) continue;
      Rgb c = kWire;
      if (x >= x0 && x < x1 && y >= y0 && y < y1)
        c = lookup(tab, static_cast<double>(y1 - 1 - y) / std::max(1, bh - 1));
      std::uint8_t* p = &img.rgb[(static_cast<std::size_t>(y) * img.width + x) * 3];
      p[0] = c.r, p[1] = c.g, p[2] = c.b;
    }
}

}  // namespace

Rgb Image::at(int x, int y) const {
  if (x < 0 || y < 0 || x >= width || y >= height)
    throw InvalidInput("Image::at(" + std::to_string(x) + ", " + std::to_string(y) +
                       ") is outside the " + std::to_string(width) + "x" + std::to_string(height) +
                       " image");
  const std::size_t k = (static_cast<std::size_t>(y) * width + x) * 3;
  if (k + 2 >= rgb.size()) throw InvalidInput("Image::at: the pixel buffer is smaller than width*height*3");
  return {rgb[k], rgb[k + 1], rgb[k + 2]};
}

Rgb colormap(const std::string& name, double t) { return lookup(table(name), t); }

std::vector<Rgb> label_colors(const std::vector<int>& labels) {
  std::vector<Rgb> out;
  out.reserve(labels.size());
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const int l = labels[k];
    if (l < -1)
      throw InvalidInput("label_colors: label " + std::to_string(l) + " at index " +
                         std::to_string(k) + " is invalid (labels are >= 0, or -1 for none)");
    if (l == -1) {
      out.push_back(kUnlabelled);
      continue;
    }
    // Golden-ratio hue steps; saturation and value cycle so that labels with
    // close hues still differ.
    const double h = 0.61803398874989485 * l + 0.05;
    const double s = (l % 3 == 0) ? 0.70 : (l % 3 == 1 ? 0.55 : 0.85);
    const double v = (l % 2 == 0) ? 0.92 : 0.78;
    out.push_back(hsv(h, s, v));
  }
  return out;
}

Image render(const std::vector<RenderItem>& items, const RenderOptions& options) {
  validate(items, options);
  const Camera cam = make_camera(items, options);
  const int ss = options.supersample;
  const int SW = options.width * ss, SH = options.height * ss;

  // Scalar range over all items.
  double smin = options.scalar_min, smax = options.scalar_max;
  bool any_scalar = false;
  {
    double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin;
    for (const auto& it : items) {
      if (it.scalar.empty()) continue;
      any_scalar = true;
      for (double s : it.scalar)
        if (std::isfinite(s)) dmin = std::min(dmin, s), dmax = std::max(dmax, s);
    }
    if (std::isnan(smin)) smin = std::isfinite(dmin) ? dmin : 0.0;
    if (std::isnan(smax)) smax = std::isfinite(dmax) ? dmax : 1.0;
    if (!(smax > smin)) smax = smin + 1.0;  // constant data: everything maps to t = 0
  }
  const Table tab = table(options.colormap);
  const std::vector<Rgb> colors = lut(tab);

  // Project every vertex once.
  std::vector<PreparedItem> prep(items.size());
  std::uint32_t next = 0;
  for (std::size_t k = 0; k < items.size(); ++k) {
    PreparedItem& p = prep[k];
    p.item = &items[k];
    const Mesh& m = *items[k].mesh;
    p.F = faces(m);
    p.first = next;
    next += static_cast<std::uint32_t>(p.F.rows());
    p.screen.resize(m.n_vertices());
    for (const auto& vh : m.vertices()) p.screen[vh.idx()] = project(cam, m.point(vh));
    if (items[k].in_front)
      for (auto& sv : p.screen) {
        // A few samples' width towards the camera (orthographic), or the
        // same share of the depth (perspective).
        if (!cam.perspective) sv.key -= 4.0 / cam.scale;
        else sv.key *= 1.0 + 2e-3;
      }
    if (options.smooth_shading) p.vertex_normal = vertex_normals(m);
    p.normal.resize(p.F.rows());
    for (Eigen::Index f = 0; f < p.F.rows(); ++f) {
      const auto& a = m.point(VH(p.F(f, 0)));
      const auto& b = m.point(VH(p.F(f, 1)));
      const auto& c = m.point(VH(p.F(f, 2)));
      const Eigen::Vector3d e1(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
      const Eigen::Vector3d e2(c[0] - a[0], c[1] - a[1], c[2] - a[2]);
      const Eigen::Vector3d n = e1.cross(e2);
      const double len = n.norm();
      p.normal[f] = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
    }
  }
  // Global triangle id → item.
  auto item_of = [&](std::uint32_t id) {
    std::size_t k = 0;
    while (k + 1 < prep.size() && id >= prep[k + 1].first) ++k;
    return k;
  };

  Image img;
  img.width = options.width;
  img.height = options.height;
  img.rgb.assign(static_cast<std::size_t>(img.width) * img.height * 3, 0);
  const double wire_width = 0.5 * ss;  // half the line width, in samples

  // Bands of whole output rows.
  const int rows_per_band = std::max(
      ss, static_cast<int>(std::min<long long>(SH, kBandSamples / SW) / ss * ss));
  Band band;
  band.width = SW;
  std::vector<Rgb> samples;
  for (int y0 = 0; y0 < SH; y0 += rows_per_band) {
    band.y0 = y0;
    band.rows = std::min(rows_per_band, SH - y0);
    const std::size_t n = static_cast<std::size_t>(band.rows) * SW;
    band.depth.assign(n, std::numeric_limits<double>::infinity());
    band.tri.assign(n, 0);
    band.b1.assign(n, 0.f);
    band.b2.assign(n, 0.f);
    for (const auto& p : prep)
      for (Eigen::Index f = 0; f < p.F.rows(); ++f)
        rasterize(band, p.screen[p.F(f, 0)], p.screen[p.F(f, 1)], p.screen[p.F(f, 2)],
                  p.first + static_cast<std::uint32_t>(f) + 1);

    // Shade the visible samples.
    samples.assign(n, options.background);
    std::size_t cached_item = 0;
    for (std::size_t s = 0; s < n; ++s) {
      if (band.tri[s] == 0) continue;
      const std::uint32_t id = band.tri[s] - 1;
      if (id < prep[cached_item].first ||
          (cached_item + 1 < prep.size() && id >= prep[cached_item + 1].first))
        cached_item = item_of(id);
      const PreparedItem& p = prep[cached_item];
      const RenderItem& it = *p.item;
      const Eigen::Index f = id - p.first;
      const int i0 = p.F(f, 0), i1 = p.F(f, 1), i2 = p.F(f, 2);
      const ScreenVertex &a = p.screen[i0], &b = p.screen[i1], &c = p.screen[i2];
      const double sb1 = band.b1[s], sb2 = band.b2[s], sb0 = 1.0 - sb1 - sb2;
      // Perspective-correct attribute weights.
      double w0 = sb0 * a.invw, w1 = sb1 * b.invw, w2 = sb2 * c.invw;
      const double wsum = w0 + w1 + w2;
      if (wsum > 0) w0 /= wsum, w1 /= wsum, w2 /= wsum;
      Rgb base = it.color;
      if (!it.scalar.empty()) {
        const double v = w0 * it.scalar[i0] + w1 * it.scalar[i1] + w2 * it.scalar[i2];
        if (std::isnan(v)) {
          base = kNanGrey;
        } else {
          const double t = std::clamp((v - smin) / (smax - smin), 0.0, 1.0);
          base = colors[static_cast<std::size_t>(std::lround(t * 1023))];
        }
      } else if (!it.vertex_colors.empty()) {
        const Rgb &ca = it.vertex_colors[i0], &cb = it.vertex_colors[i1], &cc = it.vertex_colors[i2];
        base = {to_byte(w0 * ca.r + w1 * cb.r + w2 * cc.r), to_byte(w0 * ca.g + w1 * cb.g + w2 * cc.g),
                to_byte(w0 * ca.b + w1 * cb.b + w2 * cc.b)};
      } else if (!it.face_colors.empty()) {
        base = it.face_colors[f];
      }
      // Headlight: towards the camera (orthographic) or the eye (perspective).
      Eigen::Vector3d nrm = p.normal[f];
      if (options.smooth_shading) {
        // Interpolated vertex normals, each turned to the face's side.
        Eigen::Vector3d acc = Eigen::Vector3d::Zero();
        const double wv[3] = {w0, w1, w2};
        const int iv[3] = {i0, i1, i2};
        for (int k = 0; k < 3; ++k) {
          Eigen::Vector3d vn = p.vertex_normal.row(iv[k]).transpose();
          if (vn.dot(nrm) < 0) vn = -vn;
          acc += wv[k] * vn;
        }
        if (acc.norm() > 1e-12) nrm = acc.normalized();
      }
      double lambert = std::abs(nrm.dot(cam.d));
      if (cam.perspective) {
        const auto& pa = it.mesh->point(VH(i0));
        const auto& pb = it.mesh->point(VH(i1));
        const auto& pc = it.mesh->point(VH(i2));
        const Eigen::Vector3d q(w0 * pa[0] + w1 * pb[0] + w2 * pc[0],
                                w0 * pa[1] + w1 * pb[1] + w2 * pc[1],
                                w0 * pa[2] + w1 * pb[2] + w2 * pc[2]);
        const Eigen::Vector3d l = cam.eye - q;
        const double ln = l.norm();
        if (ln > 0) lambert = std::abs(nrm.dot(l / ln));
      }
      Rgb col = shade(base, kAmbient + (1 - kAmbient) * lambert);
      if (it.wireframe) {
        // Screen distance to each edge = barycentric · 2A / |edge|.
        const double area2 = std::abs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
        const double l0 = std::hypot(c.x - b.x, c.y - b.y);
        const double l1 = std::hypot(a.x - c.x, a.y - c.y);
        const double l2 = std::hypot(b.x - a.x, b.y - a.y);
        double dist = std::numeric_limits<double>::infinity();
        if (l0 > 0) dist = std::min(dist, std::abs(sb0) * area2 / l0);
        if (l1 > 0) dist = std::min(dist, std::abs(sb1) * area2 / l1);
        if (l2 > 0) dist = std::min(dist, std::abs(sb2) * area2 / l2);
        if (dist < wire_width) col = mix(col, kWire, 0.85);
      }
      samples[s] = col;
    }

    // Box downsampling with rounding.
    const int n2 = ss * ss;
    for (int oy = y0 / ss; oy < (y0 + band.rows) / ss; ++oy)
      for (int ox = 0; ox < options.width; ++ox) {
        int sr = 0, sg = 0, sb = 0;
        for (int dy = 0; dy < ss; ++dy) {
          const std::size_t row = static_cast<std::size_t>(oy * ss + dy - y0) * SW;
          for (int dx = 0; dx < ss; ++dx) {
            const Rgb& c = samples[row + ox * ss + dx];
            sr += c.r, sg += c.g, sb += c.b;
          }
        }
        std::uint8_t* px = &img.rgb[(static_cast<std::size_t>(oy) * img.width + ox) * 3];
        px[0] = static_cast<std::uint8_t>((sr + n2 / 2) / n2);
        px[1] = static_cast<std::uint8_t>((sg + n2 / 2) / n2);
        px[2] = static_cast<std::uint8_t>((sb + n2 / 2) / n2);
      }
  }
  if (options.colorbar && any_scalar) draw_colorbar(img, tab);
  return img;
}

namespace {

void check_images(const std::vector<Image>& images, const char* what) {
  if (images.empty()) throw InvalidInput(std::string(what) + ": no images given");
  for (std::size_t k = 0; k < images.size(); ++k) {
    const Image& im = images[k];
    if (im.width <= 0 || im.height <= 0 ||
        im.rgb.size() != static_cast<std::size_t>(im.width) * im.height * 3)
      throw InvalidInput(std::string(what) + ": image " + std::to_string(k) +
                         " is empty or its buffer does not match width*height*3");
  }
}

}  // namespace

Image hconcat(const std::vector<Image>& images, Rgb background) {
  check_images(images, "hconcat");
  long long width = 0;
  int height = 0;
  for (const Image& im : images) {
    width += im.width;
    height = std::max(height, im.height);
  }
  if (width > kMaxSize * 16LL) throw InvalidInput("hconcat: the combined image is too wide");
  Image out;
  out.width = static_cast<int>(width);
  out.height = height;
  out.rgb.resize(static_cast<std::size_t>(out.width) * height * 3);
  for (std::size_t k = 0; k < out.rgb.size(); k += 3)
    out.rgb[k] = background.r, out.rgb[k + 1] = background.g, out.rgb[k + 2] = background.b;
  int x0 = 0;
  for (const Image& im : images) {
    for (int y = 0; y < im.height; ++y)
      std::memcpy(&out.rgb[(static_cast<std::size_t>(y) * out.width + x0) * 3],
                  &im.rgb[static_cast<std::size_t>(y) * im.width * 3],
                  static_cast<std::size_t>(im.width) * 3);
    x0 += im.width;
  }
  return out;
}

Image vconcat(const std::vector<Image>& images, Rgb background) {
  check_images(images, "vconcat");
  int width = 0;
  long long height = 0;
  for (const Image& im : images) {
    width = std::max(width, im.width);
    height += im.height;
  }
  if (height > kMaxSize * 16LL) throw InvalidInput("vconcat: the combined image is too tall");
  Image out;
  out.width = width;
  out.height = static_cast<int>(height);
  out.rgb.resize(static_cast<std::size_t>(out.width) * out.height * 3);
  for (std::size_t k = 0; k < out.rgb.size(); k += 3)
    out.rgb[k] = background.r, out.rgb[k + 1] = background.g, out.rgb[k + 2] = background.b;
  int y0 = 0;
  for (const Image& im : images) {
    const int x0 = (width - im.width) / 2;
    for (int y = 0; y < im.height; ++y)
      std::memcpy(&out.rgb[(static_cast<std::size_t>(y0 + y) * out.width + x0) * 3],
                  &im.rgb[static_cast<std::size_t>(y) * im.width * 3],
                  static_cast<std::size_t>(im.width) * 3);
    y0 += im.height;
  }
  return out;
}

void write_png(const Image& image, const std::filesystem::path& path) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw InvalidInput("write_png(" + path.string() + "): the image is empty or its buffer (" +
                       std::to_string(image.rgb.size()) + " bytes) does not match " +
                       std::to_string(image.width) + "x" + std::to_string(image.height) + "x3");
  png_image pi;
  std::memset(&pi, 0, sizeof pi);
  pi.version = PNG_IMAGE_VERSION;
  pi.width = static_cast<png_uint_32>(image.width);
  pi.height = static_cast<png_uint_32>(image.height);
  pi.format = PNG_FORMAT_RGB;
  png_alloc_size_t size = 0;
  if (!png_image_write_get_memory_size(pi, size, 0, image.rgb.data(), 0, nullptr)) {
    const std::string msg = pi.message;
    png_image_free(&pi);
    throw IoError("write_png(" + path.string() + "): libpng cannot encode the image: " + msg);
  }
  std::string bytes(size, '\0');
  if (!png_image_write_to_memory(&pi, bytes.data(), &size, 0, image.rgb.data(), 0, nullptr)) {
    const std::string msg = pi.message;
    png_image_free(&pi);
    throw IoError("write_png(" + path.string() + "): libpng cannot encode the image: " + msg);
  }
  bytes.resize(size);
  write_text_atomic(path, bytes);
}

Image read_png(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw IoError("read_png(" + path.string() + "): no such file (or not a regular file)");
  png_image pi;
  std::memset(&pi, 0, sizeof pi);
  pi.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&pi, path.c_str())) {
    const std::string msg = pi.message;
    png_image_free(&pi);
    throw IoError("read_png(" + path.string() + "): not a readable PNG file: " + msg);
  }
  if (static_cast<long long>(pi.width) * pi.height > kMaxPngPixels) {
    png_image_free(&pi);
    throw IoError("read_png(" + path.string() + "): the image is too large (more than 2^28 pixels)");
  }
  pi.format = PNG_FORMAT_RGB;
  Image img;
  img.width = static_cast<int>(pi.width);
  img.height = static_cast<int>(pi.height);
  img.rgb.resize(PNG_IMAGE_SIZE(pi));
  const png_color black{0, 0, 0};
  if (!png_image_finish_read(&pi, &black, img.rgb.data(), 0, nullptr)) {
    const std::string msg = pi.message;
    png_image_free(&pi);
    throw IoError("read_png(" + path.string() + "): cannot decode the PNG file: " + msg);
  }
  return img;
}

}  // namespace blend::io
