#pragma once
// One self-contained, interactive HTML page of meshes and numbers: three.js
// (Debian's libjs-three, embedded in the page), orbit and zoom, one or more
// views side by side sharing the camera, a check box per layer, colour
// legends, and tables whose cells are values of an embedded JSON report.
// Nothing is fetched when the page is viewed; it opens offline.
//
// Meshes are embedded as base64 float32 positions, uint32 triangles and
// uint8 colours (report/preview.h); a layer above the preview's triangle
// budget is decimated, and the budget shrinks until the page fits
// HtmlOptions::max_bytes. The page records script errors in
// <pre id="blend-errors"> and sets <body data-ready="1"> after its first
// frame (what the browser test reads).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "render/render.h"

namespace blend::report {

struct HtmlLayer {
  std::string id;    ///< unique, [a-z0-9_-]
  std::string name;  ///< shown next to its check box
  const Mesh* mesh = nullptr;
  std::vector<io::Rgb> vertex_colors;  ///< one per vertex, or empty: `color`
  io::Rgb color{190, 190, 200};
  bool visible = true;
  /// Drawn slightly behind coincident layers (a base under the result that
  /// lies on it), so that the layer in front does not flicker through.
  bool behind = false;
  /// Legend of a colour map: its name (render/render.h) and the range the
  /// colours span; empty colormap: no legend.
  std::string colormap;
  double scalar_min = 0.0, scalar_max = 1.0;
  std::string scalar_label;  ///< e.g. "score R"
};

struct HtmlView {
  std::string title;
  std::vector<std::string> layers;  ///< layer ids drawn in this view
};

/// A table of values of the report: rows × columns, each cell a JSON
/// pointer into HtmlPage::report ("/metrics/shape_rms"); a missing value
/// shows as "-".
struct HtmlTable {
  std::string title;
  std::vector<std::string> columns;  ///< column titles (one: a key/value table)
  struct Row {
    std::string label;
    std::vector<std::string> pointers;  ///< one per column
  };
  std::vector<Row> rows;
};

struct HtmlPage {
  std::string title;
  std::string subtitle;
  std::vector<HtmlLayer> layers;
  std::vector<HtmlView> views;  ///< empty: one view of every layer
  std::vector<HtmlTable> tables;
  nlohmann::json report = nlohmann::json::object();  ///< embedded, read by the tables
  /// Where the camera looks from: a point to orbit around, a direction from
  /// it to the eye and a radius to frame; empty: the layers' bounding sphere
  /// seen from above and aside.
  std::optional<Eigen::Vector3d> target, direction;
  double radius = 0.0;
};

/// Debian's libjs-three folder (/usr/share/javascript/three unless the build
/// set BLEND_THREE_DIR), or $BLEND_THREE_DIR when set.
std::filesystem::path default_three_dir();

struct HtmlOptions {
  /// The page's size at most (bytes); previews are decimated to fit.
  long long max_bytes = 32ll << 20;
  /// Triangles per layer at most before decimation.
  int max_faces_per_layer = 250000;
  /// Folder of Debian's libjs-three (three.min.js, examples/js/controls).
  std::filesystem::path three_dir = default_three_dir();
};

struct HtmlResult {
  long long bytes = 0;
  int decimated_layers = 0;
  int max_faces_per_layer = 0;  ///< the budget the page was written with
};

/// Writes the page atomically. Throws InvalidInput (no layer, a layer
/// without a mesh, an unknown layer id in a view, a bad colour count),
/// IoError (three.js not found — install libjs-three —, the file cannot be
/// written, or it cannot fit max_bytes).
HtmlResult write_html(const HtmlPage& page, const std::filesystem::path& path,
                      const HtmlOptions& options = {});

/// Per-vertex colours of a scalar through a colour map (render/render.h),
/// over [min, max] (NaN: the data's own range).
std::vector<io::Rgb> scalar_colors(const std::vector<double>& values, const std::string& colormap,
                                   double& min, double& max);

}  // namespace blend::report
