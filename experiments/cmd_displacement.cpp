// blend export-map / blend apply-map: displacement maps to OpenEXR and back
// (docs/displacement-maps.md).
//
// GCC 12 reports a false -Wmaybe-uninitialized for the std::string members
// of the (fully default-initialised) ApplyMapOptions aggregate.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "experiments/cli.h"
#include "io/exr.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "io/sha256.h"
#include "libblend/maps/displacement.h"
#include "libblend/maps/json.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/segment.h"
#include "libblend/pipeline/thinplate.h"

namespace blend::cli {

namespace {

struct ExportCliOptions {
  std::string patch, thinplate, out, report;
  int resolution = 0;
  int padding = 2;
  int anchor = -1;
  std::string mask = "feature";
  std::vector<double> reference{1.0, 0.0, 0.0};
  double threshold = SegmentOptions{}.threshold;
  int dilate = SegmentOptions{}.dilate;
  std::string split;
};

struct ApplyCliOptions {
  std::string base, map, out, report;
  int at = -1;
  double rotate = 0.0, scale = 1.0, height_scale = 1.0, mask_threshold = 0.0;
  std::string mode = "vector";
  bool refine = false;
  double refine_edge = 0.0;
  std::vector<double> reference{1.0, 0.0, 0.0};
};

Eigen::Vector3d vec3(const std::vector<double>& v) { return {v[0], v[1], v[2]}; }

void log_warnings(const std::vector<std::string>& w) {
  for (const auto& line : w) log("warning: " + line);
}

int run_export(const ExportCliOptions& o) {
  StageTimer timer;
  Mesh patch;
  timer.time("read", [&] { patch = io::read_mesh(o.patch); });
  Mesh thin;
  std::vector<std::uint8_t> mask;
  std::string thin_source;
  nlohmann::json seg_json = nullptr;
  if (!o.thinplate.empty()) {
    timer.time("read thin-plate", [&] { thin = io::read_mesh(o.thinplate); });
    if (o.mask == "feature") {
      // Feature vertices: those the thin-plate moved.
      const ConstPointsMap P = points(std::as_const(patch)), T = points(std::as_const(thin));
      const double tol = 1e-9 * bounding_box_diagonal(patch);
      if (P.rows() == T.rows()) {
        mask.assign(std::size_t(P.rows()), 0);
        for (Eigen::Index i = 0; i < P.rows(); ++i)
          mask[i] = (P.row(i) - T.row(i)).norm() > tol ? 1 : 0;
      }
    }
    thin_source = "thin-plate " + o.thinplate + " (sha256 " + io::file_sha256(o.thinplate) + ")";
  } else {
    SegmentOptions so;
    so.threshold = o.threshold;
    so.dilate = o.dilate;
    if (!o.split.empty()) so.split = split_method(o.split);
    SegmentResult seg;
    timer.time("segment", [&] { seg = segment(patch, so); });
    log_warnings(seg.warnings);
    ThinPlateResult tp;
    timer.time("thinplate", [&] { tp = thin_plate(patch, seg); });
    log_warnings(tp.warnings);
    thin = tp.mesh;
    if (o.mask == "feature") mask = seg.is_feature;
    thin_source = "thin-plate computed (segment threshold " + std::to_string(o.threshold) +
                  ", dilate " + std::to_string(o.dilate) + ", split " +
                  nlohmann::json(so.split).get<std::string>() + ", biharmonic fill)";
    seg_json = {{"feature_vertices", seg.feature.size()},
                {"components", seg.components.size()},
                {"thinplate_relative_residual", tp.diagnostics.relative_residual}};
  }
  if (o.mask == "feature") {
    bool any = false;
    for (auto v : mask) any |= v != 0;
    if (!mask.empty() && !any)
      throw InvalidInput("export-map: the patch equals the thin-plate everywhere: there is no "
                         "detail to export (use --mask all to export the footprint anyway)");
  }
  MakeMapOptions mo;
  mo.resolution = o.resolution;
  mo.padding = o.padding;
  mo.anchor = o.anchor;
  mo.reference = vec3(o.reference);
  mo.source = "patch " + o.patch + " (sha256 " + io::file_sha256(o.patch) + "); " + thin_source;
  mo.software = "blend " + version();
  MakeMapResult r;
  ParameterizeResult param;
  timer.time("parameterize", [&] {
    ParameterizeOptions po;
    po.what = "thin-plate";
    param = parameterize(thin, po);
  });
  timer.time("rasterize", [&] { r = make_displacement_map(patch, thin, param.uv, mask, mo); });
  timer.time("write", [&] { io::write_displacement_exr(r.map, o.out); });
  log(std::to_string(r.map.width) + " x " + std::to_string(r.map.height) + " texels of " +
      std::to_string(r.map.texel_size()) + " UV units, " + std::to_string(r.masked_texels) +
      " masked, anchor vertex " + std::to_string(r.anchor));
  if (!o.report.empty()) {
    auto j = manifest_header("export-map");
    j["inputs"] = o.thinplate.empty() ? nlohmann::json{file_entry(o.patch)}
                                      : nlohmann::json{file_entry(o.patch), file_entry(o.thinplate)};
    j["options"] = {{"resolution", o.resolution}, {"padding", o.padding}, {"anchor", o.anchor},
                    {"mask", o.mask},             {"reference", o.reference},
                    {"threshold", o.threshold},   {"dilate", o.dilate},
                    {"split", o.split.empty() ? nlohmann::json(SegmentOptions{}.split)
                                              : nlohmann::json(o.split)}};
    j["map"] = r.map;
    j["export"] = {{"anchor", r.anchor},
                   {"resolution", r.resolution},
                   {"covered_texels", r.covered_texels},
                   {"masked_texels", r.masked_texels},
                   {"max_displacement", r.max_displacement},
                   {"rotation_deg", r.rotation_deg},
                   {"parameterization",
                    {{"iterations", param.report.iterations},
                     {"converged", param.report.converged},
                     {"planar", param.planar},
                     {"flipped", param.distortion.flipped},
                     {"area_ratio", param.distortion.area_ratio},
                     {"edge_length_error_max", param.distortion.edge_length_error_max}}},
                   {"seconds", r.seconds}};
    if (!seg_json.is_null()) j["segmentation"] = seg_json;
    j["outputs"] = {file_entry(o.out)};
    j["timings"] = timer.to_json();
    io::write_json(o.report, j);
  }
  return kOk;
}

int run_apply(const ApplyCliOptions& o) {
  StageTimer timer;
  Mesh base;
  DisplacementMap map;
  timer.time("read", [&] {
    base = io::read_mesh(o.base);
    map = io::read_displacement_exr(o.map);
  });
  ApplyMapOptions ao;
  ao.at_vertex = o.at;
  ao.rotate_deg = o.rotate;
  ao.scale = o.scale;
  ao.height_scale = o.height_scale;
  ao.mask_threshold = o.mask_threshold;
  ao.mode = o.mode == "height" ? DisplacementMode::Height : DisplacementMode::Vector;
  ao.reference = vec3(o.reference);
  if (o.refine_edge > 0.0 && o.refine)
    throw InvalidInput("apply-map: give --refine or --refine-edge, not both");
  ao.refine_edge = o.refine ? refine_edge_for(map, o.scale) : o.refine_edge;
  ApplyMapResult r;
  timer.time("apply", [&] { r = apply_displacement_map(base, map, ao); });
  log_warnings(r.warnings);
  const auto& d = r.diagnostics;
  log(std::to_string(d.displaced_vertices) + " of " + std::to_string(d.region_vertices) +
      " region vertices displaced, max displacement " + std::to_string(d.max_displacement) +
      (d.vertices_added > 0 ? ", " + std::to_string(d.vertices_added) + " vertices added" : "") +
      "; deviation from the map's surface: max " + std::to_string(d.deviation_max) + " (" +
      std::to_string(100.0 * d.deviation_max_relative) + "% of its height)");
  timer.time("write", [&] { io::write_mesh(r.mesh, o.out); });
  if (!o.report.empty()) {
    auto j = manifest_header("apply-map");
    j["inputs"] = {file_entry(o.base), file_entry(o.map)};
    j["options"] = {{"at", o.at},
                    {"rotate_deg", o.rotate},
                    {"scale", o.scale},
                    {"height_scale", o.height_scale},
                    {"mode", o.mode},
                    {"mask_threshold", o.mask_threshold},
                    {"reference", o.reference},
                    {"refine_edge", ao.refine_edge}};
    j["map"] = map;
    j["apply"] = {{"region_vertices", d.region_vertices},
                  {"vertices_added", d.vertices_added},
                  {"faces_added", d.faces_added},
                  {"deviation",
                   {{"max", d.deviation_max},
                    {"rms", d.deviation_rms},
                    {"max_relative", d.deviation_max_relative},
                    {"map_height", d.map_height}}},
                  {"region_faces", d.region_faces},
                  {"region_radius", d.region_radius},
                  {"displaced_vertices", d.displaced_vertices},
                  {"masked_texels", d.masked_texels},
                  {"uncovered_texels", d.uncovered_texels},
                  {"max_displacement", d.max_displacement},
                  {"rotation_deg", d.rotation_deg},
                  {"parameterization",
                   {{"iterations", d.parameterization.iterations},
                    {"converged", d.parameterization.converged},
                    {"flipped", d.distortion.flipped},
                    {"area_ratio", d.distortion.area_ratio},
                    {"edge_length_error_max", d.distortion.edge_length_error_max}}},
                  {"warnings", r.warnings},
                  {"seconds",
                   {{"region", d.seconds_region},
                    {"parameterize", d.seconds_parameterize},
                    {"sample", d.seconds_sample},
                    {"total", d.seconds_total}}}};
    j["outputs"] = {file_entry(o.out)};
    j["timings"] = timer.to_json();
    io::write_json(o.report, j);
  }
  return kOk;
}

}  // namespace

void add_displacement(CLI::App& app, Run& run) {
  {
    auto* cmd = app.add_subcommand(
        "export-map", "sample a patch's detail (patch - thin-plate) over the thin-plate's ARAP UV "
                      "map into an OpenEXR displacement map (X Y Z height mask)");
    auto o = std::make_shared<ExportCliOptions>();
    cmd->add_option("--patch", o->patch, "input patch mesh (.obj .off .ply .stl)")->required();
    cmd->add_option("--thinplate", o->thinplate,
                    "its thin-plate (same connectivity); default: segment + biharmonic fill");
    cmd->add_option("-o,--out", o->out, "output map (.exr)")->required();
    cmd->add_option("--resolution", o->resolution,
                    "texels along the longer side of the UV footprint, in [2, 8192]; 0: 8 "
                    "texels per mean patch edge, in [256, 4096]")
        ->capture_default_str();
    cmd->add_option("--padding", o->padding, "extra texels on every side, in [0, 64]")
        ->capture_default_str();
    cmd->add_option("--anchor", o->anchor,
                    "patch vertex placed on the base vertex when applying (-1: centre of the "
                    "features)")
        ->capture_default_str();
    cmd->add_option("--mask", o->mask,
                    "mask channel: feature vertices, or all (the whole footprint)")
        ->check(CLI::IsMember({"feature", "all"}))
        ->capture_default_str();
    cmd->add_option("--reference", o->reference,
                    "world direction of the map's +u axis at the anchor (3 numbers)")
        ->expected(3);
    cmd->add_option("--threshold", o->threshold, "segmentation threshold (no --thinplate)")
        ->capture_default_str();
    cmd->add_option("--dilate", o->dilate, "segmentation dilation rings (no --thinplate)")
        ->capture_default_str();
    add_split_option(cmd, o->split);
    cmd->add_option("--report", o->report, "write a JSON report");
    cmd->callback([&run, o] { run = [o] { return run_export(*o); }; });
  }
  {
    auto* cmd = app.add_subcommand(
        "apply-map", "displace a region of a base mesh by an OpenEXR displacement map, centred "
                     "on a base vertex, along the base's tangent frame");
    auto o = std::make_shared<ApplyCliOptions>();
    cmd->add_option("--base", o->base, "base mesh (.obj .off .ply .stl)")->required();
    cmd->add_option("--map", o->map, "displacement map (.exr, from export-map)")->required();
    cmd->add_option("--at", o->at, "base vertex index the map's origin is placed on")
        ->required();
    cmd->add_option("--rotate", o->rotate, "rotation about the normal, degrees (CCW)")
        ->capture_default_str();
    cmd->add_option("--scale", o->scale, "uniform scale of the map (footprint and heights)")
        ->capture_default_str();
    cmd->add_option("--height-scale", o->height_scale, "extra factor on the displacements")
        ->capture_default_str();
    cmd->add_option("--mode", o->mode, "vector (X Y Z) or height (height channel along n)")
        ->check(CLI::IsMember({"vector", "height"}))
        ->capture_default_str();
    cmd->add_option("--mask-threshold", o->mask_threshold,
                    "displace where the sampled mask exceeds this, in [0, 1)")
        ->capture_default_str();
    cmd->add_option("--reference", o->reference,
                    "world direction of the map's +u axis at the vertex (3 numbers)")
        ->expected(3);
    cmd->add_flag("--refine", o->refine,
                  "split the base's edges under the map down to 2 texels first, so that detail "
                  "finer than the base's triangles is kept");
    cmd->add_option("--refine-edge", o->refine_edge,
                    "as --refine, down to this edge length (world units)");
    cmd->add_option("-o,--out", o->out,
                    "output mesh (the base's connectivity, plus the refined vertices and faces)")
        ->required();
    cmd->add_option("--report", o->report, "write a JSON report");
    cmd->callback([&run, o] { run = [o] { return run_apply(*o); }; });
  }
}

}  // namespace blend::cli
