// Rendering helpers of the figure drivers (experiments/figures_support.h):
// cameras, panels, colours, reference markers, sub-meshes, UV meshes.
// GCC 12 reports a false -Wmaybe-uninitialized inside OpenMesh's colour
// property (as in the other mesh-colouring sources).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <algorithm>
#include <cmath>
#include <map>

#include "experiments/figures_support.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "render/text.h"

namespace blend::cli::figures {

io::RenderItem solid(const Mesh& mesh, io::Rgb color, bool wireframe) {
  io::RenderItem it;
  it.mesh = &mesh;
  it.color = color;
  it.wireframe = wireframe;
  return it;
}

io::RenderItem scalar_item(const Mesh& mesh, std::vector<double> scalar, bool wireframe) {
  io::RenderItem it = solid(mesh, kPatchGrey, wireframe);
  it.scalar = std::move(scalar);
  return it;
}

io::RenderItem vertex_item(const Mesh& mesh, std::vector<io::Rgb> colors, bool wireframe) {
  io::RenderItem it = solid(mesh, kPatchGrey, wireframe);
  it.vertex_colors = std::move(colors);
  return it;
}

io::RenderItem face_item(const Mesh& mesh, std::vector<io::Rgb> colors, bool wireframe) {
  io::RenderItem it = solid(mesh, kPatchGrey, wireframe);
  it.face_colors = std::move(colors);
  return it;
}

int panel_width(const Context& ctx) { return ctx.quick() ? 320 : 560; }
int panel_height(const Context& ctx) { return ctx.quick() ? 240 : 420; }

io::View view_from(const Eigen::Vector3d& dir_in) {
  const Eigen::Vector3d d = dir_in.normalized();
  io::View v;
  v.azimuth_deg = std::atan2(d.y(), d.x()) * 180.0 / M_PI;
  v.elevation_deg = std::asin(std::clamp(d.z(), -1.0, 1.0)) * 180.0 / M_PI;
  // Straight down: the azimuth is arbitrary; −90 gives +x right, +y up.
  if (std::abs(d.z()) > 0.999) v.azimuth_deg = -90.0;
  v.automatic_framing = true;
  v.margin = 0.04;
  return v;
}

io::View view_at(const Eigen::Vector3d& dir, const Eigen::Vector3d& center, double extent) {
  io::View v = view_from(dir);
  v.automatic_framing = false;
  v.center = center;
  v.extent = extent;
  return v;
}

io::Image panel(const Context& ctx, const std::vector<io::RenderItem>& items, const io::View& view,
                const std::string& colormap, bool colorbar, double smin, double smax,
                const PanelText& text) {
  io::RenderOptions o;
  o.width = panel_width(ctx);
  o.height = panel_height(ctx);
  o.supersample = 3;
  o.smooth_shading = true;
  o.view = view;
  o.colormap = colormap;
  o.scalar_min = smin;
  o.scalar_max = smax;
  io::Image image = io::labelled(io::render(items, o), text.title, text.caption);
  if (colorbar)
    image = io::vconcat({image, io::colorbar_strip(colormap, smin, smax, text.scalar_label,
                                                   image.width)});
  return image;
}

io::Image panel(const Context& ctx, const std::vector<io::RenderItem>& items, const io::View& view,
                const PanelText& text) {
  return panel(ctx, items, view, "viridis", false, std::numeric_limits<double>::quiet_NaN(),
               std::numeric_limits<double>::quiet_NaN(), text);
}

void write_png(const FigureRecord& rec, const std::string& name,
               const std::vector<io::Image>& panels) {
  io::write_png(io::hconcat(panels), rec.dir / (name + ".png"));
}

std::vector<io::Rgb> mask_colors(const std::vector<std::uint8_t>& mask, io::Rgb feature,
                                 io::Rgb smooth) {
  std::vector<io::Rgb> c(mask.size());
  for (size_t i = 0; i < mask.size(); ++i) c[i] = mask[i] ? feature : smooth;
  return c;
}

Mesh markers(const std::vector<Eigen::Vector3d>& pts, double r) {
  if (pts.empty()) throw InvalidInput("markers: no points");
  MatX3 V(6 * static_cast<Eigen::Index>(pts.size()), 3);
  MatX3i F(8 * static_cast<Eigen::Index>(pts.size()), 3);
  static const int tri[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (size_t k = 0; k < pts.size(); ++k) {
    const Eigen::Index b = 6 * static_cast<Eigen::Index>(k);
    const Eigen::RowVector3d p = pts[k].transpose();
    V.row(b + 0) = p + Eigen::RowVector3d(r, 0, 0);
    V.row(b + 1) = p + Eigen::RowVector3d(-r, 0, 0);
    V.row(b + 2) = p + Eigen::RowVector3d(0, r, 0);
    V.row(b + 3) = p + Eigen::RowVector3d(0, -r, 0);
    V.row(b + 4) = p + Eigen::RowVector3d(0, 0, r);
    V.row(b + 5) = p + Eigen::RowVector3d(0, 0, -r);
    for (int f = 0; f < 8; ++f)
      F.row(8 * static_cast<Eigen::Index>(k) + f) << static_cast<int>(b) + tri[f][0],
          static_cast<int>(b) + tri[f][1], static_cast<int>(b) + tri[f][2];
  }
  return make_mesh(V, F);
}

Mesh submesh(const Mesh& mesh, const std::vector<int>& fs, std::vector<int>* vertex_map) {
  const MatX3i F = faces(mesh);
  const auto X = points(mesh);
  std::map<int, int> to_new;
  std::vector<int> order;
  MatX3i G(static_cast<Eigen::Index>(fs.size()), 3);
  for (size_t k = 0; k < fs.size(); ++k)
    for (int c = 0; c < 3; ++c) {
      const int v = F(fs[k], c);
      auto [it, inserted] = to_new.emplace(v, static_cast<int>(order.size()));
      if (inserted) order.push_back(v);
      G(static_cast<Eigen::Index>(k), c) = it->second;
    }
  MatX3 V(static_cast<Eigen::Index>(order.size()), 3);
  for (size_t i = 0; i < order.size(); ++i) V.row(static_cast<Eigen::Index>(i)) = X.row(order[i]);
  if (vertex_map) *vertex_map = order;
  return make_mesh(V, G);
}

std::vector<io::Rgb> checker_faces(const Mesh& mesh, const Eigen::Ref<const MatX2>& uv, double cell,
                                   io::Rgb a, io::Rgb b) {
  const MatX3i F = faces(mesh);
  std::vector<io::Rgb> c(static_cast<size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::RowVector2d m = (uv.row(F(f, 0)) + uv.row(F(f, 1)) + uv.row(F(f, 2))) / 3.0;
    const long i = static_cast<long>(std::floor(m.x() / cell));
    const long j = static_cast<long>(std::floor(m.y() / cell));
    c[static_cast<size_t>(f)] = ((i + j) % 2 == 0) ? a : b;
  }
  return c;
}

Mesh flat_uv_mesh(const Mesh& mesh, const Eigen::Ref<const MatX2>& uv) {
  MatX3 V = MatX3::Zero(uv.rows(), 3);
  V.leftCols<2>() = uv;
  return make_mesh(V, faces(mesh));
}

Mesh lifted(const Mesh& mesh, double offset) {
  const MatX3 N = vertex_normals(mesh);
  return with_points(mesh, points(mesh) + offset * N);
}

Mesh colored(const Mesh& mesh, const std::vector<io::Rgb>& colors) {
  if (colors.size() != mesh.n_vertices()) throw InvalidInput("colored: one colour per vertex");
  Mesh m = mesh;
  m.request_vertex_colors();
  for (const auto v : m.vertices()) {
    const auto& c = colors[static_cast<size_t>(v.idx())];
    m.set_color(v, Mesh::Color(c.r, c.g, c.b));
  }
  return m;
}

}  // namespace blend::cli::figures
