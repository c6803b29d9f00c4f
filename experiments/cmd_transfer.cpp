// blend transfer: the whole pipeline (segment → thin-plate → placement →
// region → parameterize → align → map → reconstruct), libblend/pipeline/transfer.h,
// optionally merged into the base (--merge stitch|morph: libblend/merge/merge.h).
// The program only parses the command line and writes files and the report;
// the library does the work and owns the options, their defaults, their
// checks and their JSON form. See docs/transfer.md and docs/morph.md.
//
// GCC 12 reports a false -Wmaybe-uninitialized inside OpenMesh's
// PropertyT<Vec3uc>::push_back, instantiated by request_vertex_colors().
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <cmath>
#include <filesystem>

#include "experiments/cli.h"
#include "experiments/transfer_flags.h"
#include "experiments/transfer_report.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "io/references.h"
#include "libblend/analysis/json.h"
#include "libblend/analysis/metrics.h"
#include "libblend/core/errors.h"
#include "libblend/merge/json.h"
#include "libblend/merge/merge.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/transfer.h"
#include "report/pages.h"

namespace blend::cli {

namespace {

struct TransferCliOptions {
  std::string patch, base, refs, out, report, thinplate_out, fitted_out, segmentation_out;
  std::string merge = "none", refine, blended_out, html;
  double stitch_band = StitchOptions{}.band;
  TransferFlags flags;
};

// --refine: a positive length (base units), or "patch" (the fitted patch's
// mean edge length, known after the transfer).
void apply_refine(const std::string& text, MergeOptions& m) {
  if (text.empty()) return;
  if (text == "patch") {
    m.refine_to_patch = true;
    return;
  }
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
  m.morph.refine_edge = v;
}

// The merge options of the command line; checked before the transfer runs.
MergeOptions merge_options(const TransferCliOptions& o) {
  MergeOptions m;
  m.method = o.merge == "morph" ? MergeMethod::Morph : MergeMethod::Stitch;
  if (!o.refine.empty() && o.merge != "morph")
    throw InvalidInput("--refine applies to --merge morph only (got --merge " + o.merge + ")");
  apply_refine(o.refine, m);
  m.stitch.band = o.stitch_band;
  m.measure = !o.report.empty();
  try {
    validate(m);
  } catch (const InvalidOption& e) {
    if (e.option() == "stitch.band") throw InvalidInput("--stitch-band (stitch.band): " + e.reason());
    throw;
  }
  return m;
}

}  // namespace

nlohmann::json transfer_report(const TransferResult& r) {
  nlohmann::json j;
  j["seconds"] = r.seconds;
  nlohmann::json d = r;
  d.erase("seconds");
  j["diagnostics"] = d;
  return j;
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
  cmd->add_option("--refs", o->refs, "placement references (JSON, io/references.h)");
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
  cmd->add_option("--html", o->html,
                  "also write an interactive HTML report (one self-contained file: the layers in "
                  "3-D, the report's numbers; docs/report.md)");
  cmd->add_option("--thinplate-out", o->thinplate_out, "also write the thin-plate");
  cmd->add_option("--fitted-out", o->fitted_out, "also write the fitted thin-plate");
  cmd->add_option("--segmentation-out", o->segmentation_out,
                  "also write the patch coloured by feature/smooth (PLY: with the score R)");
  o->flags.add_to(cmd);
  cmd->callback([&run, o] {
    run = [o] {
      // Every option is checked before any file is read or stage runs.
      TransferOptions t = o->flags.options();
      const bool merging = o->merge != "none";
      const MergeOptions mo = merging ? merge_options(*o) : MergeOptions{};
      StageTimer timer;
      Mesh patch, base;
      std::vector<Reference> refs;
      nlohmann::json repairs = nlohmann::json::object();
      timer.time("read", [&] {
        patch = read_input(o->patch, "patch", o->flags.repair(), &repairs);
        base = read_input(o->base, "base", o->flags.repair(), &repairs);
        if (!o->refs.empty()) refs = io::read_references(o->refs);
      });
      t.progress = [](const std::string& line) { log("  " + line); };
      log("blend transfer: " + o->patch + " -> " + o->base + " (method " + t.reconstruct.method +
          ")");
      TransferResult r;
      timer.time("transfer", [&] { r = transfer(patch, base, refs, t); });
      for (const auto& w : r.warnings) log("warning: " + w);
      // --strict: a failed gate writes no mesh (only the report, which says why).
      const bool rejected = o->flags.strict() && r.gates_failed();
      if (rejected)
        for (const auto& g : r.gates)
          if (!g.passed) log("error: transfer: quality gate " + g.name + " failed: " + g.message);
      // Merge before writing anything, so that a failed merge writes nothing.
      MergeResult merged;
      if (merging && !rejected) {
        timer.time("merge", [&] { merged = merge(base, r, mo); });
        for (const auto& w : merged.warnings) log("warning: merge: " + w);
      }
      if (!rejected) timer.time("write", [&] {
        io::write_mesh(merging ? merged.mesh : r.blended, o->out);
        if (!o->blended_out.empty()) io::write_mesh(r.blended, o->blended_out);
        if (!o->thinplate_out.empty()) io::write_mesh(r.thin_plate.mesh, o->thinplate_out);
        if (!o->fitted_out.empty()) io::write_mesh(r.fit.fitted, o->fitted_out);
        if (!o->segmentation_out.empty())
          write_segmentation(patch, r.segmentation, o->segmentation_out);
      });
      if (!rejected) log("wrote " + o->out + (merging ? " (the base merged by " + o->merge + ", " +
                                            std::to_string(merged.mesh.n_vertices()) + " vertices; "
                                      : " (") +
          std::to_string(r.reconstruction.flipped_smooth_faces) + " flipped smooth faces, " +
          std::to_string(r.seconds.total) + " s)");
      if (!o->report.empty() || !o->html.empty()) {
        auto j = manifest_header("transfer");
        j["inputs"] = {{"patch", file_entry(o->patch)}, {"base", file_entry(o->base)}};
        if (!o->refs.empty()) j["inputs"]["refs"] = file_entry(o->refs);
        j["options"] = finite_json(t);
        if (merging) j["merge_options"] = mo;
        nlohmann::json outs = nlohmann::json::array();
        if (!rejected) {
          outs.push_back(file_entry(o->out));
          for (const auto* p :
               {&o->thinplate_out, &o->fitted_out, &o->segmentation_out, &o->blended_out})
            if (!p->empty()) outs.push_back(file_entry(*p));
        }
        j["outputs"] = outs;
        j["rejected"] = rejected;
        if (o->flags.repair()) j["repairs"] = repairs;
        j.update(transfer_report(r));
        j["timings"] = timer.to_json();
        if (merging && !rejected) j["merge"] = merged;
        // Distortion metrics (libblend/analysis/metrics.h, docs/metrics.md);
        // a failure to measure is reported, not fatal: P′ is already written.
        DistortionMetrics metrics;
        bool measured = false;
        try {
          metrics = measure_distortion(patch, r.thin_plate.mesh, r.blended, r.fit.fitted,
                                       r.segmentation, &base);
          measured = true;
          j["metrics"] = metrics;
          if (!r.reconstruction.energy.empty())
            j["metrics"]["reconstruction_energy_final"] = r.reconstruction.energy.back();
        } catch (const InvalidInput& e) {
          j["metrics"] = {{"error", e.what()}};
        }
        if (!o->report.empty()) io::write_json(o->report, j);
        if (!o->html.empty() && !rejected && measured) {
          const auto page = report::transfer_page(patch, base, r, metrics, j,
                                                  "blend transfer: " + o->patch + " onto " + o->base);
          const auto written = report::write_html(page, o->html);
          log("wrote " + o->html + " (" + std::to_string(written.bytes / 1024) + " KiB" +
              (written.decimated_layers > 0
                   ? ", " + std::to_string(written.decimated_layers) + " layers decimated"
                   : std::string()) +
              ")");
        }
      }
      if (rejected)
        throw QualityRejected("transfer: quality gates failed (--strict); no mesh written");
      return kOk;
    };
  });
}

}  // namespace blend::cli
