#pragma once
// Internal pieces shared by the figure drivers (experiments/figures_*.cpp):
// fixed-format CSV tables, the generated scenes (patch × base) with their
// memoised transfers, placement, and the rendering helpers. Not a public API:
// the public entry points are in experiments/figures.h.
//
// Determinism: every number that goes into a CSV is written with
// fmt() (%.6g); scenes are generated from fixed seeds; the transfers run
// with a fixed thread count (the stages' results do not depend on it, see
// solvers/deform/arap.h) and no timing enters a CSV — wall times go to the
// manifest and timings.csv only.
#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "experiments/cli.h"
#include "experiments/figures.h"
#include "render/render.h"
#include "libblend/core/mesh.h"
#include "libblend/analysis/metrics.h"
#include "libblend/synth/synth.h"
#include "libblend/pipeline/transfer.h"

namespace blend::cli::figures {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Numbers and tables
// ---------------------------------------------------------------------------

/// "%.6g", with "nan", "inf", "-inf" for non-finite values and "0" for −0.
std::string fmt(double value);
/// Three significant digits, for the words under a panel ("-" for NaN).
std::string num(double value);

/// A CSV table with a fixed header. Cells are strings; numbers go through
/// fmt(). Fields containing a comma or a quote are quoted.
class Csv {
 public:
  explicit Csv(std::vector<std::string> header);
  /// Appends a row; InvalidInput when its size differs from the header's.
  void add(std::vector<std::string> cells);
  const std::vector<std::string>& header() const { return header_; }
  const std::vector<std::vector<std::string>>& rows() const { return rows_; }
  std::string text() const;
  void write(const fs::path& path) const;  ///< atomically

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

inline std::string cell(double v) { return fmt(v); }
inline std::string cell(int v) { return std::to_string(v); }
inline std::string cell(long v) { return std::to_string(v); }
inline std::string cell(long long v) { return std::to_string(v); }
inline std::string cell(unsigned long v) { return std::to_string(v); }
inline std::string cell(unsigned long long v) { return std::to_string(v); }
inline std::string cell(bool v) { return v ? "true" : "false"; }
inline std::string cell(const std::string& v) { return v; }
inline std::string cell(const char* v) { return v; }

/// Key/value CSV ("quantity,value") — the shape of most figure tables.
class KeyValues {
 public:
  template <class T>
  KeyValues& add(const std::string& key, const T& value) {
    csv_.add({key, cell(value)});
    return *this;
  }
  void write(const fs::path& path) const { csv_.write(path); }
  const Csv& csv() const { return csv_; }

 private:
  Csv csv_{{"quantity", "value"}};
};

// ---------------------------------------------------------------------------
// What a figure driver reports to the runner
// ---------------------------------------------------------------------------

struct FigureRecord {
  fs::path dir;  ///< DIR/NAME (created by the runner)
  nlohmann::json options = nlohmann::json::object();
  nlohmann::json seeds = nlohmann::json::object();
  nlohmann::json inputs = nlohmann::json::object();
  std::vector<std::string> notes;
  /// Wall seconds of sub-items (e.g. each transfer of the results table),
  /// for timings.csv and the manifest only.
  std::vector<std::pair<std::string, double>> item_seconds;
};

// ---------------------------------------------------------------------------
// Scenes: a generated patch placed near a base
// ---------------------------------------------------------------------------

enum class PatchKind { bumps, scratches, cages, noise };
enum class BaseKind { plane, cylinder, blade, fandisk };

const char* name_of(PatchKind kind);
const char* name_of(BaseKind kind);
inline const std::vector<PatchKind>& all_patches() {
  static const std::vector<PatchKind> v{PatchKind::bumps, PatchKind::scratches, PatchKind::cages,
                                        PatchKind::noise};
  return v;
}
inline const std::vector<BaseKind>& all_bases() {
  static const std::vector<BaseKind> v{BaseKind::plane, BaseKind::cylinder, BaseKind::blade,
                                       BaseKind::fandisk};
  return v;
}

/// Rigid frame of a placed patch: world = origin + R · local, where the
/// patch was generated in z = 0 facing +z (R's columns: the patch's u, v and
/// normal directions in the world).
struct Frame {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
};

/// Moves a generated patch (mesh, support, normals) by `frame`.
void place_patch(synth::Patch& patch, const Frame& frame);

/// Frame that puts a patch `gap` above the base point x with unit normal n,
/// its u axis along the projection of `u_hint` on the tangent plane.
Frame frame_at(const Eigen::Vector3d& x, const Eigen::Vector3d& n, const Eigen::Vector3d& u_hint,
               double gap);

struct Scene {
  PatchKind patch_kind{};
  BaseKind base_kind{};
  synth::Patch patch;  ///< placed near the base (world coordinates)
  Mesh base;
  Frame frame;
  double patch_size = 0.0;
  nlohmann::json description;  ///< generator options, seeds, placement
};

/// One transfer of a scene with one reconstruction method, and its metrics.
struct MethodRun {
  std::string method;
  TransferResult result;
  DistortionMetrics metrics;
  /// ARAP energy of P′ against P (spokes and rims, best rotations), divided
  /// by P's surface area: 0 for a rigid motion of the patch.
  double arap_energy = 0.0;
  double seconds = 0.0;  ///< transfer + metrics wall time (manifest only)
};

/// Shared state of one `blend figures` run: settings, memoised scenes and
/// transfers (a scene's transfer is computed once and used by every figure
/// and the table).
class Context {
 public:
  explicit Context(FiguresOptions options);
  const FiguresOptions& options() const { return options_; }
  bool quick() const { return options_.quick; }

  /// Path of fandisk.obj, or nullopt when it was not found.
  std::optional<fs::path> fandisk_path() const;
  bool has_base(BaseKind kind) const;

  const Scene& scene(PatchKind patch, BaseKind base);
  /// paper: the paper's split and ARAP (SplitMethod::paper, no tail
  /// anchors) instead of the defaults.
  const MethodRun& run(PatchKind patch, BaseKind base, const std::string& method,
                       bool paper = false);
  TransferOptions transfer_options(PatchKind patch, const std::string& method,
                                   bool paper = false) const;
  /// Seconds spent in run() calls that were not memoised, per key
  /// "patch/base/method" (consumed by the runner for timings).
  const std::map<std::string, double>& run_seconds() const { return run_seconds_; }

 private:
  FiguresOptions options_;
  std::map<std::pair<int, int>, std::unique_ptr<Scene>> scenes_;
  std::map<std::string, std::unique_ptr<MethodRun>> runs_;
  std::map<std::string, double> run_seconds_;
};

/// Patch resolution (vertices along a side) used by the figures.
int patch_resolution(const Context& ctx);

/// ARAP energy of `deformed` against the rest mesh (same connectivity),
/// spokes and rims with the best rotation per vertex, over rest's area.
double arap_energy_per_area(const Mesh& rest, const Eigen::Ref<const MatX3>& deformed,
                            const std::vector<int>& constrained);

/// IoU, precision and recall of a predicted mask against the truth.
struct MaskScore {
  double iou = 0, precision = 0, recall = 0;
  int predicted = 0, truth = 0, both = 0;
};
MaskScore mask_score(const std::vector<std::uint8_t>& predicted,
                     const std::vector<std::uint8_t>& truth);

/// Writes a mesh into the figure's directory (PLY keeps a scalar).
void write_mesh(const FigureRecord& rec, const Mesh& mesh, const std::string& file,
                const std::vector<double>* scalar = nullptr, const std::string& scalar_name = "");

/// Standard rows of a transfer's distortion (prefix + metric name, value).
void add_metrics(KeyValues& kv, const std::string& prefix, const MethodRun& run);

// ---------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------

inline constexpr io::Rgb kPatchGrey{200, 200, 205};
inline constexpr io::Rgb kBaseBlue{150, 170, 200};
inline constexpr io::Rgb kFeatureRed{220, 70, 60};
inline constexpr io::Rgb kSmoothGrey{185, 185, 190};
inline constexpr io::Rgb kFitGold{230, 190, 70};
inline constexpr io::Rgb kGreen{40, 170, 70};

/// Render items: one colour, a per-vertex scalar (colour map), per-vertex
/// or per-face colours; `wireframe` darkens the edges.
io::RenderItem solid(const Mesh& mesh, io::Rgb color, bool wireframe = false);
io::RenderItem scalar_item(const Mesh& mesh, std::vector<double> scalar, bool wireframe = false);
io::RenderItem vertex_item(const Mesh& mesh, std::vector<io::Rgb> colors, bool wireframe = false);
io::RenderItem face_item(const Mesh& mesh, std::vector<io::Rgb> colors, bool wireframe = false);

/// Panel size (smaller with --quick).
int panel_width(const Context& ctx);
int panel_height(const Context& ctx);

/// Camera looking at the scene from direction `dir` (towards the camera).
io::View view_from(const Eigen::Vector3d& dir);
/// Same, framed on a sphere of diameter `extent` around `center`.
io::View view_at(const Eigen::Vector3d& dir, const Eigen::Vector3d& center, double extent);

/// The words of a panel: a title above it (e.g. the method), a caption
/// below it (e.g. the metric it shows), and the label of its colour bar.
struct PanelText {
  PanelText(std::string title_ = "", std::string caption_ = "", std::string scalar_label_ = "")
      : title(std::move(title_)), caption(std::move(caption_)), scalar_label(std::move(scalar_label_)) {}
  std::string title, caption, scalar_label;
};

/// Renders one panel with the figure's panel size, smooth shading and
/// anti-aliasing; with `colorbar`, a labelled horizontal colour bar under it
/// over [scalar_min, scalar_max] (which must then be given).
io::Image panel(const Context& ctx, const std::vector<io::RenderItem>& items, const io::View& view,
                const std::string& colormap = "viridis", bool colorbar = false,
                double scalar_min = std::numeric_limits<double>::quiet_NaN(),
                double scalar_max = std::numeric_limits<double>::quiet_NaN(),
                const PanelText& text = {});
/// The same without a colour map.
io::Image panel(const Context& ctx, const std::vector<io::RenderItem>& items, const io::View& view,
                const PanelText& text);

/// Writes panels side by side as DIR/NAME/NAME.png.
void write_png(const FigureRecord& rec, const std::string& name,
               const std::vector<io::Image>& panels);

/// Feature mask → per-vertex colours (red features, grey support).
std::vector<io::Rgb> mask_colors(const std::vector<std::uint8_t>& mask,
                                 io::Rgb feature = kFeatureRed, io::Rgb smooth = kSmoothGrey);

/// Small octahedra of `radius` at the points, as one mesh (reference dots).
Mesh markers(const std::vector<Eigen::Vector3d>& points, double radius);

/// The faces `faces` of `mesh` as a new mesh (vertices renumbered in order
/// of first use); `vertex_map`, when given, receives new → old vertex.
Mesh submesh(const Mesh& mesh, const std::vector<int>& faces, std::vector<int>* vertex_map = nullptr);

/// Checkerboard colours per face from UV coordinates (cells of `cell` units).
std::vector<io::Rgb> checker_faces(const Mesh& mesh, const Eigen::Ref<const MatX2>& uv, double cell,
                                   io::Rgb a = {30, 30, 30}, io::Rgb b = kFitGold);

/// The mesh with z = 0 and its UV coordinates as x, y.
Mesh flat_uv_mesh(const Mesh& mesh, const Eigen::Ref<const MatX2>& uv);

/// A display copy of the mesh moved by `offset` along its vertex normals
/// (so that a mesh lying on the base is not hidden by it in a render).
Mesh lifted(const Mesh& mesh, double offset);

/// A copy of the mesh with per-vertex colours (written to PLY/OBJ/OFF).
Mesh colored(const Mesh& mesh, const std::vector<io::Rgb>& colors);

// ---------------------------------------------------------------------------
// The figure drivers (one function per registry entry)
// ---------------------------------------------------------------------------

void fig03_thinplate(Context&, FigureRecord&);
void fig04_biharmonic(Context&, FigureRecord&);
void fig05_arap_vs_biharmonic(Context&, FigureRecord&);
void fig07_segmentation(Context&, FigureRecord&);
void fig09_references(Context&, FigureRecord&);
void fig10_region(Context&, FigureRecord&);
void fig11_uv_maps(Context&, FigureRecord&);
void fig12_fitted(Context&, FigureRecord&);
void fig13_reconstruction(Context&, FigureRecord&);
void fig14_tilt(Context&, FigureRecord&);
void fig15_stitch(Context&, FigureRecord&);
void fig16_morph(Context&, FigureRecord&);
void fig17_blade_bumps(Context&, FigureRecord&);
void fig18_blade_scratches(Context&, FigureRecord&);
void fig19_cage_segmentation(Context&, FigureRecord&);
void fig20_cage_blend(Context&, FigureRecord&);
void fig21_noise(Context&, FigureRecord&);
void table_results(Context&, FigureRecord&);

}  // namespace blend::cli::figures
