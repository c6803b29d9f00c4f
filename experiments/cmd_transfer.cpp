// blend transfer: the whole pipeline (segment → thin-plate → placement →
// region → parameterize → align → map → reconstruct), libblend/pipeline/transfer.h,
// optionally merged into the base (--merge stitch|morph: libblend/merge/stitch.h,
// libblend/merge/morph.h). See docs/transfer.md and docs/morph.md.
//
// GCC 12 reports a false -Wmaybe-uninitialized inside OpenMesh's
// PropertyT<Vec3uc>::push_back, instantiated by request_vertex_colors().
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>

#include "experiments/cli.h"
#include "experiments/fit_report.h"
#include "experiments/quality_report.h"
#include "experiments/transfer_report.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "io/references.h"
#include "libblend/core/errors.h"
#include "libblend/merge/morph.h"
#include "libblend/merge/stitch.h"
#include "libblend/analysis/metrics.h"
#include "libblend/analysis/quality.h"
#include "libblend/pipeline/transfer.h"

namespace blend::cli {

void write_segmentation(const Mesh& patch, const SegmentResult& seg,
                        const std::filesystem::path& out);

namespace {

struct TransferCliOptions {
  std::string patch, base, refs, out, report, thinplate_out, fitted_out, segmentation_out;
  std::string merge = "none", refine, blended_out;
  double stitch_band = StitchOptions{}.band;
  int auto_refs = 0;
  std::string method = "arap";
  std::string solver = "cholmod";
  std::string blend = "auto";
  std::string arap_init = "biharmonic";
  std::vector<std::string> params;
  int threads = 0;
  TransferOptions t;
};

const char* blend_name(BoundaryBlend b) {
  switch (b) {
    case BoundaryBlend::Off: return "off";
    case BoundaryBlend::On: return "on";
    default: return "auto";
  }
}

const char* init_name(ArapInitialGuess g) {
  switch (g) {
    case ArapInitialGuess::Fitted: return "fitted";
    case ArapInitialGuess::Rest: return "rest";
    default: return "biharmonic";
  }
}

// --refine: a positive length (base units), or "patch" (the fitted patch's
// mean edge length, known after the transfer): std::nullopt.
std::optional<double> parse_refine(const std::string& text) {
  if (text == "patch") return std::nullopt;
  double v = 0.0;
  try {
    size_t used = 0;
    v = std::stod(text, &used);
    if (used != text.size()) throw std::invalid_argument(text);
  } catch (const std::logic_error&) {
    throw InvalidInput("--refine expects a positive edge length or 'patch', got '" + text + "'");
  }
  if (!(v > 0.0) || !std::isfinite(v))
    throw InvalidInput("--refine must be a positive, finite edge length (base units) or 'patch', "
                       "got " + text);
  return v;
}

// The merged mesh and its report (stitch or morph).
struct Merged {
  Mesh mesh;
  nlohmann::json report;
  std::vector<std::string> warnings;
};

Merged merge_into_base(const TransferCliOptions& o, const Mesh& base, const TransferResult& r) {
  Merged m;
  if (o.merge == "stitch") {
    StitchOptions so;
    so.band = o.stitch_band;
    const auto t0 = std::chrono::steady_clock::now();
    StitchResult s = stitch(base, r, so);
    const double sec =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    m.report = {{"method", "stitch"},
                {"band", so.band},
                {"base_faces_removed", s.base_faces_removed},
                {"gap_triangles", s.gap_triangles},
                {"hole_boundary_vertices", s.hole_boundary_vertices},
                {"patch_boundary_vertices", s.patch_boundary_vertices},
                {"seconds", sec},
                {"warnings", s.warnings}};
    m.warnings = s.warnings;
    m.mesh = std::move(s.mesh);
  } else {
    MorphOptions mo;
    if (!o.refine.empty()) mo.refine_edge = parse_refine(o.refine).value_or(refine_edge_for(r));
    MorphResult mr = morph(base, r, mo);
    m.report = {{"method", "morph"},
                {"refine_edge", mo.refine_edge},
                {"patch_mean_edge", refine_edge_for(r)},
                {"moved_vertices", mr.moved.size()},
                {"vertices_added", mr.vertices_added},
                {"faces_added", mr.faces_added},
                {"footprint_faces", mr.footprint_faces},
                {"folded_faces", mr.flipped_faces},
                {"max_footprint_edge", mr.max_footprint_edge},
                {"seconds_refine", mr.seconds_refine},
                {"seconds_morph", mr.seconds_morph},
                {"warnings", mr.warnings}};
    if (!o.report.empty()) {
      const MorphDeviation d = morph_deviation(base, r, mr);
      m.report["deviation"] = {{"hausdorff", d.hausdorff},
                               {"patch_to_mesh", d.patch_to_mesh},
                               {"mesh_to_patch", d.mesh_to_patch},
                               {"rms", d.rms},
                               {"feature_height", d.feature_height},
                               {"hausdorff_over_feature_height", d.relative()}};
    }
    m.warnings = mr.warnings;
    m.mesh = std::move(mr.mesh);
  }
  if (!o.report.empty()) m.report["quality"] = to_json(mesh_quality(m.mesh));
  m.report = finite_json(m.report);
  return m;
}

}  // namespace

nlohmann::json transfer_options_json(const TransferOptions& o) {
  const auto& r = o.reconstruct;
  return {{"solver", o.solver},
          {"threads", o.num_threads},
          {"segment",
           {{"threshold", o.segment.threshold},
            {"lambda", o.segment.lambda},
            {"dilate", o.segment.dilate},
            {"erode", o.segment.erode},
            {"force_boundary_smooth", o.segment.force_boundary_smooth},
            {"refine", o.segment.refine},
            {"refine_fraction", o.segment.refine_fraction}}},
          {"thinplate",
           {{"method", o.thin_plate.method == ThinPlateMethod::Split ? "split" : "biharmonic"}}},
          {"fit",
           {{"auto_references_k", o.fit.auto_references.k},
            {"region", o.fit.region.method == RegionMethod::Rings ? "rings" : "geodesic"},
            {"geodesic_margin", o.fit.geodesic_margin},
            {"max_growths", o.fit.max_growths},
            {"align", o.fit.align_method == AlignMethod::Ceres ? "ceres" : "procrustes"}}},
          {"reconstruct",
           {{"method", r.method},
            {"solver", r.solver},
            {"arap_tolerance", r.arap.tolerance},
            {"arap_max_iterations", r.arap.max_iterations},
            {"arap_anderson", r.arap.anderson},
            {"arap_initial_guess", init_name(r.arap_initial_guess)},
            {"lattice_ratio", r.lattice.ratio},
            {"lattice_min_vertices", r.lattice.min_vertices},
            {"parameters", r.parameters},
            {"blend", blend_name(r.blend)},
            {"blend_width", r.blend_width}}}};
}

nlohmann::json transfer_seconds_json(const TransferResult& r) {
  const auto& s = r.seconds;
  const auto& f = s.fit_stages;
  return {{"validate", s.validate},
          {"segment", s.segment},
          {"thinplate", s.thin_plate},
          {"fit", s.fit},
          {"placement", f.placement},
          {"region", f.region},
          {"parameterize_patch", f.parameterize_patch},
          {"parameterize_region", f.parameterize_region},
          {"align", f.align},
          {"map", f.map},
          {"reconstruct", s.reconstruct},
          {"reconstruct_precompute", r.reconstruction.seconds_precompute},
          {"reconstruct_solve", r.reconstruction.seconds_solve},
          {"reconstruct_blend", r.reconstruction.seconds_blend},
          {"reconstruct_prepare", s.reconstruct_prepare},
          {"total", s.total}};
}

nlohmann::json transfer_diagnostics_json(const TransferResult& r) {
  const auto& seg = r.segmentation;
  nlohmann::json comps = nlohmann::json::array();
  for (size_t c = 0; c < seg.components.size(); ++c)
    comps.push_back({{"id", c},
                     {"vertices", seg.components[c].vertices.size()},
                     {"touches_boundary", seg.components[c].touches_boundary}});
  const auto& tp = r.thin_plate.diagnostics;
  const auto& fit = r.fit;
  const auto& rec = r.reconstruction;
  nlohmann::json metrics = nlohmann::json::object();
  for (const auto& [k, v] : rec.metrics) metrics[k] = v;
  const double e0 = rec.energy.empty() ? 0.0 : rec.energy.front();
  const double e1 = rec.energy.empty() ? 0.0 : rec.energy.back();
  return finite_json(
      {{"patch", {{"vertices", r.blended.n_vertices()}, {"faces", r.blended.n_faces()}}},
       {"segmentation",
        {{"feature_vertices", seg.feature.size()},
         {"smooth_vertices", seg.smooth.size()},
         {"components", comps},
         {"warnings", seg.warnings}}},
       {"thinplate",
        {{"free_vertices", tp.free_vertices},
         {"relative_residual", tp.relative_residual},
         {"refinement_steps", tp.refinement_steps},
         {"iterations", tp.iterations},
         {"max_displacement", tp.max_displacement}}},
       {"fit",
        {{"references", fit.references.size()},
         {"auto_references", fit.auto_references},
         {"patch_flipped", fit.patch_flipped},
         {"region_vertices", fit.region.mesh.n_vertices()},
         {"region_growths", fit.region_growths},
         {"region_radius", fit.region_radius},
         {"patch_uv",
          {{"iterations", fit.patch_uv.report.iterations},
           {"converged", fit.patch_uv.report.converged},
           {"flipped", fit.patch_uv.report.flipped},
           {"planar", fit.patch_uv.planar},
           {"energy", fit.patch_uv.report.energy}}},
         {"region_uv",
          {{"iterations", fit.region_uv.report.iterations},
           {"converged", fit.region_uv.report.converged},
           {"flipped", fit.region_uv.report.flipped},
           {"planar", fit.region_uv.planar},
           {"energy", fit.region_uv.report.energy}}},
         {"alignment",
          {{"angle", fit.alignment.angle},
           {"scale", fit.alignment.scale},
           {"rms", fit.alignment.rms},
           {"max_residual", fit.alignment.max_residual}}}}},
       {"reconstruct",
        {{"method", rec.method},
         {"iterations", rec.iterations},
         {"converged", rec.converged},
         {"energy_initial", e0},
         {"energy_final", e1},
         {"energy", rec.energy.size() <= 1000 ? nlohmann::json(rec.energy) : nlohmann::json()},
         {"relative_residual", rec.relative_residual},
         {"flipped_faces", rec.flipped_faces},
         {"flipped_smooth_faces", rec.flipped_smooth_faces},
         {"max_detail_over_diagonal", rec.max_detail},
         {"metrics", metrics},
         {"blend",
          {{"applied", rec.blend.applied},
           {"reason", rec.blend.reason},
           {"width", rec.blend.width},
           {"band_vertices", rec.blend.band_vertices},
           {"faded_components", rec.blend.faded_components},
           {"max_removed", rec.blend.max_removed}}}}},
       {"warnings", r.warnings}});
}

nlohmann::json distortion_json(const DistortionMetrics& m) {
  nlohmann::json comps = nlohmann::json::array();
  for (size_t c = 0; c < m.components.size(); ++c) {
    const auto& k = m.components[c];
    comps.push_back({{"id", c},
                     {"vertices", k.vertices},
                     {"height", k.height},
                     {"diameter", k.diameter},
                     {"shape_rms", k.shape_rms},
                     {"shape_max", k.shape_max},
                     {"apex", k.apex},
                     {"foot", k.foot},
                     {"tilt_before_deg", k.tilt_before},
                     {"tilt_after_deg", k.tilt_after},
                     {"tilt_change_deg", k.tilt_change},
                     {"rigid_residual", k.rigid_residual}});
  }
  nlohmann::json j = {
      {"components", comps},
      {"shape_rms", m.shape_rms},
      {"shape_max", m.shape_max},
      {"tilt_change_max_deg", m.tilt_change_max},
      {"tilt_change_mean_deg", m.tilt_change_mean},
      {"rigid_residual_max", m.rigid_residual_max},
      {"rigid_residual_mean", m.rigid_residual_mean},
      {"stretch",
       {{"quantiles", {0.0, 0.05, 0.5, 0.95, 1.0}},
        {"edge_ratio", m.stretch.edge_ratio},
        {"area_ratio", m.stretch.area_ratio},
        {"flipped_faces", m.stretch.flipped_faces},
        {"degenerate_faces", m.stretch.degenerate_faces}}}};
  if (m.base.measured)
    j["base_distance"] = {{"rms", m.base.rms},
                          {"max", m.base.max},
                          {"rms_relative", m.base.rms_relative},
                          {"max_relative", m.base.max_relative}};
  return finite_json(j);
}

void write_segmentation(const Mesh& patch, const SegmentResult& seg,
                        const std::filesystem::path& out) {
  Mesh m = patch;
  m.request_vertex_colors();
  for (auto v : m.vertices())
    m.set_color(v, seg.is_feature[static_cast<size_t>(v.idx())] ? Mesh::Color(228, 26, 28)
                                                                 : Mesh::Color(180, 180, 180));
  io::WriteOptions wo;
  if (io::mesh_format(out) == io::MeshFormat::Ply) {
    wo.scalar_name = "R";
    wo.scalar = &seg.score;
  }
  io::write_mesh(m, out, wo);
}

void add_transfer(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "transfer", "transfer a patch's detail onto a base: segment, thin-plate, fit, reconstruct "
                  "(paper 3); writes the blended patch, or with --merge the base merged with it");
  auto o = std::make_shared<TransferCliOptions>();
  cmd->add_option("--patch", o->patch, "patch mesh (.obj .off .ply .stl), placed near the base")
      ->required();
  cmd->add_option("--base", o->base, "base mesh")->required();
  auto* refs = cmd->add_option("--refs", o->refs, "placement references (JSON, io/references.h)");
  cmd->add_option("--auto-refs", o->auto_refs,
                  "automatic references: the K closest thin-plate/base vertex pairs (default 20)")
      ->excludes(refs);
  cmd->add_option("-o,--out", o->out,
                  "blended patch P' (mesh file); with --merge stitch|morph the merged base")
      ->required();
  cmd->add_option("--merge", o->merge,
                  "merge P' into the base: none (P' alone), stitch (cut the base, fill the gap), "
                  "morph (move the base onto P')")
      ->check(CLI::IsMember({"none", "stitch", "morph"}))
      ->capture_default_str();
  cmd->add_option("--refine", o->refine,
                  "--merge morph: first split base edges under the footprint longer than EDGE "
                  "(base units), or 'patch' for the patch's mean edge length");
  cmd->add_option("--stitch-band", o->stitch_band,
                  "--merge stitch: extra band removed around the footprint, fraction of its UV "
                  "diagonal")
      ->capture_default_str();
  cmd->add_option("--blended-out", o->blended_out,
                  "with --merge: also write the blended patch P' alone");
  cmd->add_option("--report", o->report,
                  "JSON report: options, inputs, outputs, per-stage seconds, diagnostics");
  cmd->add_option("--thinplate-out", o->thinplate_out, "also write the thin-plate");
  cmd->add_option("--fitted-out", o->fitted_out, "also write the fitted thin-plate");
  cmd->add_option("--segmentation-out", o->segmentation_out,
                  "also write the patch coloured by feature/smooth (PLY: with the score R)");
  cmd->add_option("--method", o->method, "reconstruction method")
      ->check(CLI::IsMember(reconstruction_method_names()))
      ->capture_default_str();
  cmd->add_option("--solver", o->solver, "linear solver of every stage")
      ->check(CLI::IsMember(solvers::linear_solver_names()))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "threads (0: hardware, at most 8)")
      ->capture_default_str();
  cmd->add_option("--threshold", o->t.segment.threshold, "segmentation threshold tau in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--dilate", o->t.segment.dilate, "rings of feature dilation")
      ->capture_default_str();
  cmd->add_option("--max-iterations", o->t.reconstruct.arap.max_iterations,
                  "ARAP iterations at most")
      ->capture_default_str();
  cmd->add_option("--tolerance", o->t.reconstruct.arap.tolerance,
                  "ARAP relative energy change to stop")
      ->capture_default_str();
  cmd->add_option("--anderson", o->t.reconstruct.arap.anderson,
                  "ARAP Anderson acceleration history (0: plain local-global)")
      ->check(CLI::Range(0, 50))
      ->capture_default_str();
  cmd->add_option("--arap-init", o->arap_init, "ARAP initial guess")
      ->check(CLI::IsMember({"biharmonic", "fitted", "rest"}))
      ->capture_default_str();
  cmd->add_option("--lattice-ratio", o->t.reconstruct.lattice.ratio,
                  "lattice size as a fraction of the patch vertices")
      ->capture_default_str();
  cmd->add_option("--blend", o->blend,
                  "boundary blending: auto (when features touch the boundary), on, off")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  cmd->add_option("--blend-width", o->t.reconstruct.blend_width,
                  "blending band width relative to the patch's bounding-box diagonal")
      ->capture_default_str();
  cmd->add_option("--param", o->params, "method parameter NAME=VALUE (repeatable)");
  cmd->callback([&run, o] {
    run = [o] {
      namespace fs = std::filesystem;
      StageTimer timer;
      Mesh patch, base;
      std::vector<Reference> refs;
      timer.time("read", [&] {
        patch = io::read_mesh(o->patch);
        base = io::read_mesh(o->base);
        if (!o->refs.empty()) refs = io::read_references(o->refs);
      });
      TransferOptions t = o->t;
      t.solver = o->solver;
      t.num_threads = o->threads;
      t.reconstruct.method = o->method;
      if (o->auto_refs > 0) t.fit.auto_references.k = o->auto_refs;
      t.reconstruct.blend = o->blend == "on"    ? BoundaryBlend::On
                            : o->blend == "off" ? BoundaryBlend::Off
                                                : BoundaryBlend::Auto;
      t.reconstruct.arap_initial_guess = o->arap_init == "fitted" ? ArapInitialGuess::Fitted
                                         : o->arap_init == "rest" ? ArapInitialGuess::Rest
                                                                  : ArapInitialGuess::Biharmonic;
      for (const auto& p : o->params) {
        const auto eq = p.find('=');
        if (eq == std::string::npos || eq == 0)
          throw InvalidInput("--param expects NAME=VALUE, got '" + p + "'");
        try {
          size_t used = 0;
          const double v = std::stod(p.substr(eq + 1), &used);
          if (used != p.size() - eq - 1) throw std::invalid_argument(p);
          t.reconstruct.parameters[p.substr(0, eq)] = v;
        } catch (const std::logic_error&) {
          throw InvalidInput("--param " + p + ": the value is not a number");
        }
      }
      if (!o->refine.empty() && o->merge != "morph")
        throw InvalidInput("--refine applies to --merge morph only (got --merge " + o->merge + ")");
      if (!o->refine.empty()) parse_refine(o->refine);  // a bad value fails before the transfer
      if (!(o->stitch_band >= 0.0) || !std::isfinite(o->stitch_band))
        throw InvalidInput("--stitch-band must be a finite fraction >= 0");
      t.progress = [](const std::string& line) { log("  " + line); };
      log("blend transfer: " + o->patch + " -> " + o->base + " (method " + o->method + ")");
      TransferResult r;
      timer.time("transfer", [&] { r = transfer(patch, base, refs, t); });
      for (const auto& w : r.warnings) log("warning: " + w);
      // Merge before writing anything, so that a failed merge writes nothing.
      Merged merged;
      const bool merging = o->merge != "none";
      if (merging) {
        timer.time("merge", [&] { merged = merge_into_base(*o, base, r); });
        for (const auto& w : merged.warnings) log("warning: merge: " + w);
      }
      timer.time("write", [&] {
        if (merging) {
          io::write_mesh(merged.mesh, o->out);
          if (!o->blended_out.empty()) io::write_mesh(r.blended, o->blended_out);
        } else {
          io::write_mesh(r.blended, o->out);
          if (!o->blended_out.empty()) io::write_mesh(r.blended, o->blended_out);
        }
        if (!o->thinplate_out.empty()) io::write_mesh(r.thin_plate.mesh, o->thinplate_out);
        if (!o->fitted_out.empty()) io::write_mesh(r.fit.fitted, o->fitted_out);
        if (!o->segmentation_out.empty())
          write_segmentation(patch, r.segmentation, o->segmentation_out);
      });
      log("wrote " + o->out + (merging ? " (the base merged by " + o->merge + ", " +
                                            std::to_string(merged.mesh.n_vertices()) + " vertices; "
                                      : " (") +
          std::to_string(r.reconstruction.flipped_smooth_faces) + " flipped smooth faces, " +
          std::to_string(r.seconds.total) + " s)");
      if (!o->report.empty()) {
        auto j = manifest_header("transfer");
        j["inputs"] = {{"patch", file_entry(o->patch)}, {"base", file_entry(o->base)}};
        if (!o->refs.empty()) j["inputs"]["refs"] = file_entry(o->refs);
        j["options"] = finite_json(transfer_options_json(t));
        j["options"]["merge"] = o->merge;
        if (o->merge == "morph") j["options"]["refine"] = o->refine.empty() ? "0" : o->refine;
        if (o->merge == "stitch") j["options"]["stitch_band"] = o->stitch_band;
        nlohmann::json outs = nlohmann::json::array({file_entry(o->out)});
        for (const auto* p :
             {&o->thinplate_out, &o->fitted_out, &o->segmentation_out, &o->blended_out})
          if (!p->empty()) outs.push_back(file_entry(*p));
        j["outputs"] = outs;
        j["seconds"] = finite_json(transfer_seconds_json(r));
        j["timings"] = timer.to_json();
        j["diagnostics"] = transfer_diagnostics_json(r);
        if (merging) j["merge"] = merged.report;
        // Distortion metrics (libblend/analysis/metrics.h, docs/metrics.md); a
        // failure to measure is reported, not fatal: P′ is already written.
        try {
          j["metrics"] = distortion_json(measure_distortion(
              patch, r.thin_plate.mesh, r.blended, r.fit.fitted, r.segmentation, &base));
          if (!r.reconstruction.energy.empty())
            j["metrics"]["reconstruction_energy_final"] = r.reconstruction.energy.back();
        } catch (const InvalidInput& e) {
          j["metrics"] = {{"error", e.what()}};
        }
        io::write_json(o->report, j);
      }
      return kOk;
    };
  });
}

}  // namespace blend::cli
