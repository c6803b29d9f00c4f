// blend compare: segments and fits once (prepare_transfer), reconstructs with
// several methods on that preparation and prints one table of run time and
// distortion metrics (libblend/analysis/metrics.h, docs/metrics.md).
// GCC 12 reports a false -Wmaybe-uninitialized inside the options aggregates
// (as in cmd_transfer.cpp).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "experiments/cli.h"
#include "experiments/transfer_flags.h"
#include "experiments/transfer_report.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "io/references.h"
#include "libblend/analysis/json.h"
#include "libblend/analysis/metrics.h"
#include "libblend/core/errors.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/transfer.h"
#include "report/pages.h"

namespace blend::cli {

namespace {

struct CompareCliOptions {
  std::string patch, base, refs, json, html;
  std::vector<std::string> methods = {"arap", "biharmonic", "lattice"};
  TransferFlags flags;
};

}  // namespace

void add_compare(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "compare", "segment and fit once, then reconstruct with several methods and print one table "
                 "of time and distortion metrics (docs/metrics.md)");
  auto o = std::make_shared<CompareCliOptions>();
  cmd->add_option("--patch", o->patch, "patch mesh, placed near the base")->required();
  cmd->add_option("--base", o->base, "base mesh")->required();
  cmd->add_option("--refs", o->refs, "placement references (JSON)");
  cmd->add_option("--methods", o->methods,
                  "reconstruction methods, comma-separated (any registered names)")
      ->delimiter(',')
      ->capture_default_str();
  o->flags.add_to(cmd, TransferFlags::Scope::transfer_without_method);
  cmd->add_option("--json", o->json, "also write the rows and full metrics as JSON");
  cmd->add_option("--html", o->html,
                  "also write an interactive HTML page: each method's result side by side, "
                  "coloured by shape error, and the table (docs/report.md)");
  cmd->callback([&run, o] {
    run = [o] {
      // Every option, and every method name, is checked before any work.
      TransferOptions t = o->flags.options();
      for (const auto& method : o->methods) {
        TransferOptions m = t;
        m.reconstruct.method = method;
        try {
          validate(m);
        } catch (const InvalidOption& e) {
          throw InvalidInput("--methods: " + e.reason());
        }
      }
      const Mesh patch = read_input(o->patch, "patch", o->flags.repair());
      const Mesh base = read_input(o->base, "base", o->flags.repair());
      std::vector<Reference> refs;
      if (!o->refs.empty()) refs = io::read_references(o->refs);
      auto j = manifest_header("compare");
      j["inputs"] = {{"patch", file_entry(o->patch)}, {"base", file_entry(o->base)}};
      if (!o->refs.empty()) j["inputs"]["refs"] = file_entry(o->refs);
      j["options"] = finite_json(t);
      t.progress = [](const std::string& l) { log("  " + l); };
      // Stages 1–7 once; stage 8 once per method on the same preparation.
      log("blend compare: segment and fit once");
      const PreparedTransfer prepared = prepare_transfer(patch, base, refs, t);
      for (const auto& w : prepared.warnings) log("warning: " + w);
      enforce_gates(prepared.gates, o->flags.strict(), "compare");
      j["prepare_seconds"] = prepared.seconds.prepare;
      nlohmann::json rows = nlohmann::json::array();
      std::ostringstream table;
      char line[256];
      std::snprintf(line, sizeof line, "%-16s %9s %10s %10s %9s %10s %8s\n", "method",
                    "seconds", "shape_rms", "shape_max", "tilt_max", "rigid_res", "flipped");
      table << line;
      std::vector<TransferResult> results;
      std::vector<DistortionMetrics> all_metrics;
      for (const auto& method : o->methods) {
        log("blend compare: method " + method);
        TransferResult r = reconstruct(prepared, method);
        for (const auto& w : r.reconstruction.warnings) log("warning: reconstruct: " + w);
        const double seconds = r.seconds.reconstruct;
        const DistortionMetrics m = measure_distortion(patch, r.thin_plate.mesh, r.blended,
                                                       r.fit.fitted, r.segmentation, &base);
        // No component with an axis: no tilt to show (docs/metrics.md).
        char tilt[32];
        if (std::isnan(m.tilt_change_max))
          std::snprintf(tilt, sizeof tilt, "%9s", "-");
        else
          std::snprintf(tilt, sizeof tilt, "%9.3f", m.tilt_change_max);
        std::snprintf(line, sizeof line, "%-16s %9.3f %10.4f %10.4f %s %10.5f %8d\n",
                      method.c_str(), seconds, m.shape_rms, m.shape_max, tilt,
                      m.rigid_residual_max, r.reconstruction.flipped_faces);
        table << line;
        nlohmann::json row = {{"method", method},
                              {"seconds", seconds},
                              {"shape_rms", m.shape_rms},
                              {"shape_max", m.shape_max},
                              {"tilt_change_max_deg", m.tilt_change_max},
                              {"rigid_residual_max", m.rigid_residual_max},
                              {"flipped_faces", r.reconstruction.flipped_faces},
                              {"support_flipped_faces", m.stretch.flipped_faces},
                              {"metrics", m},
                              {"stage_seconds", r.seconds}};
        if (!r.reconstruction.energy.empty())
          row["reconstruction_energy_final"] = r.reconstruction.energy.back();
        rows.push_back(finite_json(row));
        if (!o->html.empty()) {
          results.push_back(std::move(r));
          all_metrics.push_back(m);
        }
      }
      std::cout << "stages 1-7 (segment, thin-plate, fit) once: "
                << std::to_string(prepared.seconds.prepare) << " s; seconds below: stage 8\n";
      std::cout << table.str();
      j["rows"] = rows;
      if (!o->json.empty()) io::write_json(o->json, j);
      if (!o->html.empty()) {
        const auto page = report::compare_page(patch, base, o->methods, results, all_metrics, j,
                                               "blend compare: " + o->patch + " onto " + o->base);
        const auto written = report::write_html(page, o->html);
        log("wrote " + o->html + " (" + std::to_string(written.bytes / 1024) + " KiB)");
      }
      return kOk;
    };
  });
}

}  // namespace blend::cli
