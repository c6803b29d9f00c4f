#include "report/pages.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "libblend/core/geometry.h"
#include "render/text.h"

namespace blend::report {

namespace {

using json = nlohmann::json;

constexpr io::Rgb kBaseGrey{200, 200, 205}, kPatchGrey{175, 180, 195}, kPlateBlue{120, 160, 215},
    kFittedGreen{110, 180, 120};

/// The 99th percentile of the nonzero values (the colour scale's top: a few
/// spikes do not wash out the rest); 1e-3 when there is none.
double scale_top(const std::vector<const std::vector<double>*>& fields) {
  std::vector<double> v;
  for (const auto* f : fields)
    for (double x : *f)
      if (x > 0 && std::isfinite(x)) v.push_back(x);
  if (v.empty()) return 1e-3;
  std::sort(v.begin(), v.end());
  return std::max(1e-6, v[std::size_t(0.99 * double(v.size() - 1))]);
}

HtmlLayer solid(const std::string& id, const std::string& name, const Mesh& mesh, io::Rgb color,
                bool visible, bool behind = false) {
  HtmlLayer l;
  l.behind = behind;
  l.id = id;
  l.name = name;
  l.mesh = &mesh;
  l.color = color;
  l.visible = visible;
  return l;
}

HtmlLayer scalar_layer(const std::string& id, const std::string& name, const Mesh& mesh,
                       const std::vector<double>& values, const std::string& colormap, double lo,
                       double hi, const std::string& label, bool visible) {
  HtmlLayer l = solid(id, name, mesh, kPatchGrey, visible);
  l.colormap = colormap;
  l.scalar_min = lo;
  l.scalar_max = hi;
  l.scalar_label = label;
  l.vertex_colors = scalar_colors(values, colormap, l.scalar_min, l.scalar_max);
  return l;
}

const char* kShapeLabel = "shape error |d' - d| / h (features; grey: smooth part)";

/// The per-vertex shape error with the smooth vertices NaN (drawn grey).
std::vector<double> feature_error(const DistortionMetrics& m, const SegmentResult& seg) {
  std::vector<double> e = m.vertex_shape_error;
  for (std::size_t i = 0; i < e.size() && i < seg.is_feature.size(); ++i)
    if (!seg.is_feature[i]) e[i] = std::numeric_limits<double>::quiet_NaN();
  return e;
}

}  // namespace

void frame_transfer(HtmlPage& page, const Mesh& blended, const Mesh& fitted) {
  const ConstPointsMap P = points(blended);
  if (P.rows() == 0) return;
  const Eigen::Vector3d c = P.colwise().mean().transpose();
  const MatX3 n = vertex_normals(fitted);
  Eigen::Vector3d up = n.colwise().sum().transpose();
  if (up.norm() < 1e-12) up = Eigen::Vector3d::UnitZ();
  up.normalize();
  // A side direction perpendicular to the normal, towards +z where it can.
  Eigen::Vector3d side = Eigen::Vector3d::UnitZ() - up.z() * up;
  if (side.norm() < 0.2) side = Eigen::Vector3d::UnitX() - up.x() * up;
  side.normalize();
  const double tilt = 50.0 * M_PI / 180.0;
  page.target = c;
  page.direction = std::cos(tilt) * up + std::sin(tilt) * side;
  page.radius = 0.55 * bounding_box_diagonal(blended);
}

io::View page_view(const HtmlPage& page) {
  io::View v;
  if (!page.target || !page.direction || !(page.radius > 0)) return v;
  const Eigen::Vector3d d = page.direction->normalized();
  v.azimuth_deg = std::atan2(d.y(), d.x()) * 180.0 / M_PI;
  v.elevation_deg = std::asin(std::clamp(d.z(), -1.0, 1.0)) * 180.0 / M_PI;
  v.automatic_framing = false;
  v.center = *page.target;
  v.extent = 2.0 * page.radius;
  return v;
}

io::Image before_after(const Mesh& patch, const Mesh& base, const TransferResult& r,
                       const DistortionMetrics& m, const HtmlPage& page, int w, int h) {
  io::RenderOptions ro;
  ro.width = w;
  ro.height = h;
  ro.supersample = 3;
  ro.view = page_view(page);
  io::RenderItem b;
  b.mesh = &base;
  b.color = kBaseGrey;
  io::RenderItem p;
  p.mesh = &patch;
  p.color = {215, 120, 70};
  p.in_front = true;
  const io::Image before = io::render({b, p}, ro);
  io::RenderItem after_item;
  after_item.mesh = &r.blended;
  std::vector<double> e = feature_error(m, r.segmentation);
  const double top = scale_top({&m.vertex_shape_error});
  after_item.scalar = e;
  after_item.in_front = true;
  ro.colormap = "viridis";
  ro.scalar_min = 0.0;
  ro.scalar_max = top;
  const io::Image after = io::render({b, after_item}, ro);
  char caption[160];
  std::snprintf(caption, sizeof caption, "shape error RMS %.4f, max %.4f; tilt max %s", m.shape_rms,
                m.shape_max,
                std::isnan(m.tilt_change_max)
                    ? "-"
                    : (std::to_string(m.tilt_change_max).substr(0, 5) + " deg").c_str());
  io::Image right = io::labelled(after, "after: " + r.reconstruction.method, caption);
  const io::Image bar = io::colorbar_strip("viridis", 0.0, top, kShapeLabel, right.width);
  right = io::vconcat({right, bar});
  const io::Image left = io::labelled(before, "before: the patch over the base",
                                      std::to_string(patch.n_vertices()) + " patch vertices");
  return io::hconcat({left, right});
}

HtmlPage transfer_page(const Mesh& patch, const Mesh& base, const TransferResult& r,
                       const DistortionMetrics& m, const json& report, const std::string& title) {
  HtmlPage page;
  page.title = title;
  page.subtitle = "method " + r.reconstruction.method + "; " + std::to_string(patch.n_vertices()) +
                  "-vertex patch on a " + std::to_string(base.n_vertices()) + "-vertex base";
  const double top = scale_top({&m.vertex_shape_error});
  page.layers.push_back(scalar_layer("result", "result P' (shape error)", r.blended,
                                     feature_error(m, r.segmentation), "viridis", 0.0, top,
                                     kShapeLabel, true));
  page.layers.push_back(solid("base", "base", base, kBaseGrey, true, true));
  page.layers.push_back(solid("fitted", "fitted thin-plate", r.fit.fitted, kFittedGreen, false, true));
  page.layers.push_back(scalar_layer("segmentation", "segmentation: score R", patch,
                                     r.segmentation.score, "viridis", 0.0, 1.0, "R", false));
  page.layers.push_back(solid("patch", "patch P", patch, kPatchGrey, false));
  page.layers.push_back(solid("thin_plate", "thin-plate", r.thin_plate.mesh, kPlateBlue, false));
  page.report = report;
  HtmlTable t;
  t.title = "Numbers (from the JSON report)";
  t.columns = {"value"};
  const std::vector<std::pair<const char*, const char*>> rows = {
      {"method", "/diagnostics/reconstruct/method"},
      {"shape error RMS", "/metrics/shape_rms"},
      {"shape error max", "/metrics/shape_max"},
      {"tilt change max (deg)", "/metrics/tilt_change_max_deg"},
      {"components with an axis", "/metrics/tilt_components"},
      {"rigid residual max", "/metrics/rigid_residual_max"},
      {"fitted to base, max / diagonal", "/metrics/base_distance/max_relative"},
      {"feature vertices", "/diagnostics/segmentation/feature_vertices"},
      {"feature components", "/diagnostics/segmentation/component_count"},
      {"flipped faces", "/diagnostics/reconstruct/flipped_faces"},
      {"iterations", "/diagnostics/reconstruct/iterations"},
      {"seconds, total", "/seconds/total"}};
  for (const auto& [label, pointer] : rows) t.rows.push_back({label, {pointer}});
  page.tables.push_back(std::move(t));
  frame_transfer(page, r.blended, r.fit.fitted);
  return page;
}

HtmlPage compare_page(const Mesh& patch, const Mesh& base, const std::vector<std::string>& methods,
                      const std::vector<TransferResult>& results,
                      const std::vector<DistortionMetrics>& metrics, const json& report,
                      const std::string& title) {
  HtmlPage page;
  page.title = title;
  page.subtitle = std::to_string(methods.size()) + " methods on one preparation; " +
                  std::to_string(patch.n_vertices()) + "-vertex patch";
  std::vector<const std::vector<double>*> fields;
  for (const auto& m : metrics) fields.push_back(&m.vertex_shape_error);
  const double top = scale_top(fields);
  page.layers.push_back(solid("base", "base", base, kBaseGrey, true, true));
  if (!results.empty())
    page.layers.push_back(solid("fitted", "fitted thin-plate", results.front().fit.fitted,
                                kFittedGreen, false, true));
  HtmlTable t;
  t.title = "Numbers (from the JSON report)";
  for (std::size_t k = 0; k < methods.size(); ++k) {
    const std::string id = "result-" + std::to_string(k);
    page.layers.push_back(scalar_layer(id, methods[k] + " (shape error)", results[k].blended,
                                       feature_error(metrics[k], results[k].segmentation),
                                       "viridis", 0.0, top, kShapeLabel, true));
    page.views.push_back({methods[k], {"base", "fitted", id}});
    t.columns.push_back(methods[k]);
  }
  const std::vector<std::pair<const char*, const char*>> rows = {
      {"shape error RMS", "shape_rms"},
      {"shape error max", "shape_max"},
      {"tilt change max (deg)", "tilt_change_max_deg"},
      {"rigid residual max", "rigid_residual_max"},
      {"flipped faces", "flipped_faces"},
      {"seconds (stage 8)", "seconds"}};
  for (const auto& [label, key] : rows) {
    HtmlTable::Row row{label, {}};
    for (std::size_t k = 0; k < methods.size(); ++k)
      row.pointers.push_back("/rows/" + std::to_string(k) + "/" + key);
    t.rows.push_back(std::move(row));
  }
  page.tables.push_back(std::move(t));
  page.report = report;
  if (!results.empty()) frame_transfer(page, results.front().blended, results.front().fit.fitted);
  return page;
}

HtmlPage view_page(const std::vector<const Mesh*>& meshes, const std::vector<std::string>& names,
                   const std::string& title) {
  HtmlPage page;
  page.title = title;
  page.subtitle = std::to_string(meshes.size()) + (meshes.size() == 1 ? " mesh" : " meshes");
  json list = json::array();
  HtmlTable t;
  t.title = "Meshes";
  t.columns = {"vertices", "faces", "bbox diagonal"};
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const io::Rgb color = k == 0 ? kPatchGrey : io::label_colors({int(k) - 1})[0];
    page.layers.push_back(solid("mesh-" + std::to_string(k), names[k], *meshes[k], color, true));
    list.push_back({{"name", names[k]},
                    {"vertices", meshes[k]->n_vertices()},
                    {"faces", meshes[k]->n_faces()},
                    {"bounding_box_diagonal", bounding_box_diagonal(*meshes[k])}});
    const std::string p = "/meshes/" + std::to_string(k) + "/";
    t.rows.push_back({names[k], {p + "vertices", p + "faces", p + "bounding_box_diagonal"}});
  }
  page.report = {{"meshes", list}};
  page.tables.push_back(std::move(t));
  return page;
}

}  // namespace blend::report
