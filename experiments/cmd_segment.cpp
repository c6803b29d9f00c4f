// blend segment / blend thinplate: stages 1 and 2 (paper §3.1), see
// docs/segmentation.md.
//
// GCC 12 reports a false -Wmaybe-uninitialized inside OpenMesh's
// PropertyT<Vec3uc>::push_back, instantiated by request_vertex_colors().
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <algorithm>
#include <array>

#include "experiments/cli.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/segment.h"
#include "libblend/pipeline/thinplate.h"

namespace blend::cli {

namespace {

struct SegmentCliOptions {
  std::string patch, out, report;
  SegmentOptions seg;
  bool keep_boundary = false;  // --no-force-boundary
  bool no_fill = false;
  bool free_boundary = false;
  bool no_refine = false;
  std::string split;
  std::string combine = "max", rotation = "face-min";
};

void add_segment_options(CLI::App* cmd, SegmentCliOptions& o) {
  cmd->add_option("--patch", o.patch, "input patch mesh (.obj .off .ply .stl)")->required();
  cmd->add_option("-o,--out", o.out, "output mesh")->required();
  cmd->add_option("--report", o.report, "write a JSON report (options, components, timings)");
  cmd->add_option("--threshold", o.seg.threshold, "feature threshold tau on R in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--lambda", o.seg.lambda, "smoothing time t = lambda * (mean edge length)^2")
      ->capture_default_str();
  cmd->add_option("--percentile", o.seg.percentile, "normalisation percentile of F_d, F_r")
      ->capture_default_str();
  cmd->add_option("--min-scale-fraction", o.seg.min_scale_fraction,
                  "normalisation scale >= this fraction of the maximum")
      ->capture_default_str();
  cmd->add_option("--min-component", o.seg.min_component_size,
                  "drop feature components with fewer vertices")
      ->capture_default_str();
  cmd->add_option("--erode", o.seg.erode, "rings of erosion after filling")->capture_default_str();
  cmd->add_option("--dilate", o.seg.dilate, "rings of dilation after erosion")
      ->capture_default_str();
  cmd->add_option("--combine", o.combine, "R = max(Fd, Fr) or their mean")
      ->check(CLI::IsMember({"max", "mean"}))
      ->capture_default_str();
  cmd->add_option("--rotation", o.rotation, "normal rotation measure")
      ->check(CLI::IsMember({"face-min", "vertex"}))
      ->capture_default_str();
  cmd->add_flag("--no-fill", o.no_fill, "do not fill smooth islands enclosed by features");
  cmd->add_flag("--no-force-boundary", o.keep_boundary,
                "allow patch-boundary vertices to be features");
  cmd->add_flag("--free-boundary", o.free_boundary,
                "let the boundary move in the smoothing step");
  add_split_option(cmd, o.split);
  cmd->add_option("--capture-fraction", o.seg.capture_fraction,
                  "split whole: keep vertices higher than this fraction of their region's peak")
      ->capture_default_str();
  cmd->add_flag("--no-refine", o.no_refine,
                "skip the height refinement (step 6): features are the thresholded score only");
  cmd->add_option("--refine-fraction", o.seg.refine_fraction,
                  "refinement: keep vertices higher than this fraction of their region's peak")
      ->capture_default_str();
  cmd->add_option("--refine-rings", o.seg.refine_rings,
                  "refinement: least growth of each component, and most rings added beyond it")
      ->capture_default_str();
  cmd->add_option("--wall-angle", o.seg.wall_angle_deg,
                  "refinement: faces steeper than this (degrees) keep their feet as features")
      ->capture_default_str();
  cmd->add_flag("--require-disk", o.seg.require_disk,
                "refuse a patch that is not a single-boundary disk");
  cmd->add_option("--solver", o.seg.solver,
                  "linear solver of the smoothing step: cg-jacobi|cholmod|ldlt|cg|...")
      ->check(linear_solver_check())
      ->capture_default_str();
  cmd->add_option("--refine-solver", o.seg.refine_solver,
                  "linear solver of the refinement's thin-plate: cholmod|ldlt|cg|...")
      ->check(linear_solver_check())
      ->capture_default_str();
}

SegmentOptions finish(const SegmentCliOptions& o) {
  SegmentOptions s = o.seg;
  s.fill_holes = !o.no_fill;
  s.force_boundary_smooth = !o.keep_boundary;
  s.fix_boundary = !o.free_boundary;
  if (o.no_refine) s.split = SplitMethod::paper;
  if (!o.split.empty()) {
    if (o.no_refine && o.split != "paper")
      throw InvalidInput("--no-refine is --split paper; it contradicts --split " + o.split);
    s.split = split_method(o.split);
  }
  s.combine = o.combine == "mean" ? ScoreCombination::Mean : ScoreCombination::Max;
  s.rotation = o.rotation == "vertex" ? RotationMeasure::VertexNormals : RotationMeasure::FaceMin;
  return s;
}

/// Smooth vertices grey, each feature component its own colour.
void color_labels(Mesh& mesh, const SegmentResult& r) {
  static const std::array<Mesh::Color, 8> palette = {
      Mesh::Color(228, 26, 28),  Mesh::Color(55, 126, 184), Mesh::Color(77, 175, 74),
      Mesh::Color(152, 78, 163), Mesh::Color(255, 127, 0), Mesh::Color(255, 255, 51),
      Mesh::Color(166, 86, 40),  Mesh::Color(247, 129, 191)};
  mesh.request_vertex_colors();
  for (auto v : mesh.vertices()) mesh.set_color(v, Mesh::Color(180, 180, 180));
  for (std::size_t c = 0; c < r.components.size(); ++c)
    for (int v : r.components[c].vertices) mesh.set_color(VH(v), palette[c % palette.size()]);
}

void log_warnings(const std::vector<std::string>& w) {
  for (const auto& line : w) log("warning: " + line);
}

}  // namespace

void add_segment(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "segment", "split a patch into feature and smooth vertices (paper 3.1); writes R as the "
                 "PLY scalar \"R\" and the labels as colours");
  auto o = std::make_shared<SegmentCliOptions>();
  add_segment_options(cmd, *o);
  cmd->callback([&run, o] {
    run = [o] {
      StageTimer timer;
      Mesh patch;
      timer.time("read", [&] { patch = io::read_mesh(o->patch); });
      const SegmentOptions so = finish(*o);
      SegmentResult r;
      timer.time("segment", [&] { r = segment(patch, so); });
      log_warnings(r.warnings);
      log(std::to_string(r.feature.size()) + " feature vertices in " +
          std::to_string(r.components.size()) + " components (" +
          std::to_string(r.diagnostics.above_threshold) + " above the threshold)");
      Mesh out = patch;
      color_labels(out, r);
      io::WriteOptions wo;
      const bool ply = io::mesh_format(o->out) == io::MeshFormat::Ply;
      if (ply) {
        wo.scalar_name = "R";
        wo.scalar = &r.score;
      } else {
        log("note: " + o->out + " is not PLY: labels are written as colours, R is not stored");
      }
      timer.time("write", [&] { io::write_mesh(out, o->out, wo); });
      if (!o->report.empty()) {
        auto j = manifest_header("segment");
        j["inputs"] = {file_entry(o->patch)};
        j["options"] = so;
        j["segmentation"] = finite_json(r);
        j["outputs"] = {file_entry(o->out)};
        j["timings"] = timer.to_json();
        io::write_json(o->report, j);
      }
      return kOk;
    };
  });
}

void add_thinplate(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "thinplate", "segment a patch and replace its features by the biharmonic fill (paper 3.1); "
                   "writes the thin-plate (same connectivity)");
  auto o = std::make_shared<SegmentCliOptions>();
  auto method = std::make_shared<std::string>("biharmonic");
  auto tp_solver = std::make_shared<std::string>("cholmod");
  add_segment_options(cmd, *o);
  cmd->add_option("--method", *method, "biharmonic (Q = L M^-1 L) or split (two Laplace solves)")
      ->check(CLI::IsMember({"biharmonic", "split"}))
      ->capture_default_str();
  cmd->add_option("--thinplate-solver", *tp_solver,
                  "linear solver of the thin-plate system (mg-pcg / multigrid: algebraic "
                  "multigrid with the [1 x y z] near-null space)")
      ->check(linear_solver_check())
      ->capture_default_str();
  auto mg_direct = std::make_shared<int>(ThinPlateOptions{}.multigrid_direct_size);
  cmd->add_option("--mg-direct-size", *mg_direct,
                  "mg-pcg / multigrid: components of the system with at most this many "
                  "unknowns are factored directly (0: all multigrid)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->callback([&run, o, method, tp_solver, mg_direct] {
    run = [o, method, tp_solver, mg_direct] {
      StageTimer timer;
      Mesh patch;
      timer.time("read", [&] { patch = io::read_mesh(o->patch); });
      const SegmentOptions so = finish(*o);
      SegmentResult seg;
      timer.time("segment", [&] { seg = segment(patch, so); });
      log_warnings(seg.warnings);
      ThinPlateOptions to;
      to.method = *method == "split" ? ThinPlateMethod::Split : ThinPlateMethod::Biharmonic;
      to.solver = *tp_solver;
      to.multigrid_direct_size = *mg_direct;
      ThinPlateResult tp;
      timer.time("thinplate", [&] { tp = thin_plate(patch, seg, to); });
      log_warnings(tp.warnings);
      log(std::to_string(tp.diagnostics.free_vertices) + " vertices filled, relative residual " +
          std::to_string(tp.diagnostics.relative_residual));
      timer.time("write", [&] { io::write_mesh(tp.mesh, o->out); });
      if (!o->report.empty()) {
        auto j = manifest_header("thinplate");
        j["inputs"] = {file_entry(o->patch)};
        j["options"] = {{"segment", so}, {"thin_plate", to}};
        j["segmentation"] = finite_json(seg);
        j["thin_plate"] = finite_json(tp);
        j["outputs"] = {file_entry(o->out)};
        j["timings"] = timer.to_json();
        io::write_json(o->report, j);
      }
      return kOk;
    };
  });
}

}  // namespace blend::cli
