// blend demo [--out DIR]: the embedded default. Generates a turbine-blade
// base, a bump patch and a scratch patch placed just off its leading edge at
// mid-span, runs the full transfer (segment → thin-plate → fit → reconstruct,
// libblend/pipeline/transfer.h) of each — the paper's figures 17 (bumps bent around
// the leading edge) and 18 (scratches bending around it) — and writes the
// inputs, the blended patches and a JSON manifest (inputs, options, version,
// outputs with sha256, per-stage seconds, diagnostics).
//
// GCC 12 reports a false -Wmaybe-uninitialized on the std::string members of
// TransferOptions' nested option aggregates when the struct is copied.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <cmath>
#include <Eigen/Geometry>
#include <filesystem>

#include <iostream>

#include "experiments/cli.h"
#include "libblend/analysis/json.h"
#include "libblend/analysis/metrics.h"
#include "render/render.h"
#include "report/pages.h"
#include "experiments/transfer_flags.h"
#include "experiments/transfer_report.h"
#include "libblend/pipeline/json.h"
#include "experiments/synth_cli.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/transfer.h"
#include "libblend/core/validate.h"

namespace blend::cli {

namespace {

struct DemoOptions {
  std::string out = "out/demo";
  int patch_resolution = 65;
  double patch_size = 0.4;       ///< relative to the blade chord
  double gap = 0.02;             ///< patch offset from the base, relative to the chord
  std::uint64_t seed = 1;
  bool no_scratch = false;
  TransferFlags flags;
};

// Rigid frame that puts the patch (built in z = 0 facing +z) just outside
// the leading edge at mid-span, facing away from the blade.
struct Placement {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  int base_vertex = -1;
};

Placement leading_edge_placement(const Mesh& blade, const synth::BladeOptions& b, double gap) {
  // Section k at mid-span; its leading-edge vertex is local index n_around/2
  // (see synth::blade's vertex layout).
  const int k = (b.n_span - 1) / 2;
  const int le = k * b.n_around + b.n_around / 2;
  const MatX3 N = vertex_normals(blade);
  const auto X = points(blade);
  Placement p;
  p.base_vertex = le;
  const Eigen::Vector3d n = N.row(le).transpose();
  const Eigen::Vector3d span(0, 0, 1);
  const Eigen::Vector3d eu = (span - span.dot(n) * n).normalized();
  const Eigen::Vector3d ev = n.cross(eu);
  p.R.col(0) = eu;
  p.R.col(1) = ev;
  p.R.col(2) = n;
  p.t = X.row(le).transpose() + gap * b.chord * n;
  return p;
}

}  // namespace

void add_demo(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "demo", "generate a blade and a bump patch near its leading edge and run the pipeline");
  auto o = std::make_shared<DemoOptions>();
  cmd->add_option("-o,--out", o->out, "output directory")->capture_default_str();
  cmd->add_option("--patch-resolution", o->patch_resolution, "patch vertices along a side")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "bump placement seed")->capture_default_str();
  o->flags.add_to(cmd);
  cmd->add_flag("--no-scratch", o->no_scratch, "only the bump transfer (figure 17)");
  cmd->callback([&run, o] {
    run = [o] {
      namespace fs = std::filesystem;
      TransferOptions topt = o->flags.options();  // checked before any work
      const fs::path dir = o->out;
      fs::create_directories(dir);
      StageTimer timer;
      nlohmann::json timings_extra = nlohmann::json::array();
      nlohmann::json manifest = manifest_header("demo");
      log("blend demo -> " + dir.string());

      GenerateOptions base_opt{.kind = "blade"};
      const auto blade_opt = blade_options(base_opt);
      Mesh blade;
      synth::Patch patch;
      Placement place;
      timer.time("generate", [&] {
        blade = make_base(base_opt);
        GenerateOptions patch_opt{.kind = "bump",
                                  .resolution = o->patch_resolution,
                                  .size = o->patch_size * blade_opt.chord,
                                  .count = 3,
                                  .amplitude = 0.02 * blade_opt.chord,
                                  .feature_size = 0.025 * blade_opt.chord,
                                  .seed = o->seed};
        patch = make_patch(patch_opt);
        place = leading_edge_placement(blade, blade_opt, o->gap);
        auto X = points(patch.mesh);
        X = (X * place.R.transpose()).rowwise() + place.t.transpose();
        patch.support = (patch.support * place.R.transpose()).rowwise() + place.t.transpose();
      });

      ValidationReport base_report, patch_report;
      timer.time("validate", [&] {
        base_report = validate(blade);
        patch_report = validate(patch.mesh);
        require_valid(base_report, "base");
        require_valid(patch_report, "patch");
      });

      // Scratch patch (figure 18): same size and placement, grooves across it.
      synth::Patch scratch;
      if (!o->no_scratch) {
        timer.time("generate scratch", [&] {
          synth::ScratchOptions so;
          so.patch.resolution = o->patch_resolution;
          so.patch.size = o->patch_size * blade_opt.chord;
          so.patch.seed = o->seed;
          so.count = 2;
          so.length = 0.6 * so.patch.size;
          so.width = 0.05 * so.patch.size;
          so.depth = 0.015 * so.patch.size;
          scratch = synth::scratch_patch(so);
          auto X = points(scratch.mesh);
          X = (X * place.R.transpose()).rowwise() + place.t.transpose();
        });
      }

      const fs::path base_file = dir / "base.ply", patch_file = dir / "patch.ply",
                     truth_file = dir / "patch-truth.json";
      const fs::path scratch_file = dir / "scratch.ply";
      timer.time("write", [&] {
        io::write_mesh(blade, base_file);
        write_patch(patch, patch_file, truth_file);
        if (!o->no_scratch) write_patch(scratch, scratch_file, "");
      });

      // The full transfer of each patch onto the leading edge.
      topt.progress = [](const std::string& line) { log("    " + line); };
      nlohmann::json transfers = nlohmann::json::object();
      std::vector<fs::path> blended_files;
      std::vector<std::string> pictures;
      auto run_transfer = [&](const std::string& name, const Mesh& p) {
        log("  transfer " + name + " (" + std::to_string(p.n_vertices()) + " vertices, method " +
            topt.reconstruct.method + ")");
        const TransferResult tr = transfer(p, blade, {}, topt);
        for (const auto& w : tr.warnings) log("    warning: " + w);
        enforce_gates(tr.gates, o->flags.strict(), "demo " + name);
        const nlohmann::json report = transfer_report(tr);
        for (const char* st : {"segment", "thin_plate", "fit", "reconstruct"}) {
          timings_extra.push_back({{"stage", name + "/" + st}, {"seconds", report["seconds"][st]}});
        }
        const fs::path out = dir / ("blended-" + name + ".ply");
        const fs::path fitted = dir / ("fitted-" + name + ".ply");
        io::write_mesh(tr.blended, out);
        io::write_mesh(tr.fit.fitted, fitted);
        blended_files.push_back(out);
        blended_files.push_back(fitted);
        // What to look at: the interactive page (index.html for the first
        // transfer) and a before/after picture from the page's camera.
        const DistortionMetrics metrics =
            measure_distortion(p, tr.thin_plate.mesh, tr.blended, tr.fit.fitted, tr.segmentation, &blade);
        nlohmann::json page_report = report;
        page_report["metrics"] = metrics;
        const auto page = report::transfer_page(p, blade, tr, metrics, page_report,
                                                "blend demo: " + name + " patch onto the blade");
        const fs::path html = dir / (blended_files.size() == 2 ? "index.html" : name + ".html");
        const fs::path png = dir / ("before-after-" + name + ".png");
        report::write_html(page, html);
        io::write_png(report::before_after(p, blade, tr, metrics, page), png);
        blended_files.push_back(html);
        blended_files.push_back(png);
        pictures.push_back(html.string());
        pictures.push_back(png.string());
        transfers[name] = report["diagnostics"];
        transfers[name]["seconds"] = report["seconds"];
      };
      run_transfer("bump", patch.mesh);
      if (!o->no_scratch) run_transfer("scratch", scratch.mesh);

      manifest["options"] = {{"patch_resolution", o->patch_resolution},
                             {"patch_size_over_chord", o->patch_size},
                             {"gap_over_chord", o->gap},
                             {"seed", o->seed},
                             {"blade",
                              {{"max_camber", blade_opt.max_camber},
                               {"camber_position", blade_opt.camber_position},
                               {"thickness", blade_opt.thickness},
                               {"chord", blade_opt.chord},
                               {"span", blade_opt.span},
                               {"twist_deg", blade_opt.twist_deg},
                               {"taper", blade_opt.taper},
                               {"n_around", blade_opt.n_around},
                               {"n_span", blade_opt.n_span}}}};
      manifest["options"]["transfer"] = finite_json(topt);
      manifest["inputs"] = {{"base", "generated blade"},
                            {"patch", "generated bump patch"},
                            {"scratch", o->no_scratch ? "none" : "generated scratch patch"}};
      manifest["placement"] = {
          {"base_vertex", place.base_vertex},
          {"rotation",
           {{place.R(0, 0), place.R(0, 1), place.R(0, 2)},
            {place.R(1, 0), place.R(1, 1), place.R(1, 2)},
            {place.R(2, 0), place.R(2, 1), place.R(2, 2)}}},
          {"translation", {place.t.x(), place.t.y(), place.t.z()}}};
      manifest["diagnostics"] = {
          {"base", {{"vertices", base_report.vertices}, {"faces", base_report.faces},
                    {"genus", base_report.genus}, {"boundary_loops", base_report.boundary_loops}}},
          {"patch", {{"vertices", patch_report.vertices}, {"faces", patch_report.faces},
                     {"boundary_loops", patch_report.boundary_loops},
                     {"features", patch.features.size()}}},
          {"transfers", transfers}};
      manifest["pipeline"] = {{"stages_run",
                               {"generate", "validate", "write", "segment", "thinplate",
                                "placement", "region", "parameterize", "align", "map",
                                "reconstruct"}},
                              {"stages_pending", {"merge"}}};
      manifest["outputs"] = {file_entry(base_file), file_entry(patch_file),
                             file_entry(truth_file)};
      if (!o->no_scratch) manifest["outputs"].push_back(file_entry(scratch_file));
      for (const auto& f : blended_files) manifest["outputs"].push_back(file_entry(f));
      nlohmann::json timings = timer.to_json();
      for (const auto& t : timings_extra) timings.push_back(t);
      manifest["timings"] = timings;
      double total = 0.0;
      for (const auto& t : timings) total += t["seconds"].get<double>();
      manifest["total_seconds"] = total;
      io::write_json(dir / "manifest.json", manifest);
      log("wrote " + (dir / "manifest.json").string());
      // Where to look (printed even with --quiet: it is the demo's answer).
      std::cout << "open " << (dir / "index.html").string() << " in a browser (the transfer in 3-D)\n";
      for (const auto& f : pictures)
        if (f.size() > 4 && f.substr(f.size() - 4) == ".png") std::cout << "picture: " << f << "\n";
      return kOk;
    };
  });
}

}  // namespace blend::cli
