// blend compare: runs the transfer with several reconstruction methods on
// the same inputs and prints one table of run time and distortion metrics
// (libblend/analysis/metrics.h, docs/metrics.md).
// GCC 12 reports a false -Wmaybe-uninitialized inside the options aggregates
// (as in cmd_transfer.cpp).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "experiments/cli.h"
#include "experiments/fit_report.h"
#include "experiments/transfer_report.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "io/references.h"
#include "libblend/core/errors.h"
#include "libblend/analysis/metrics.h"
#include "libblend/pipeline/transfer.h"

namespace blend::cli {

nlohmann::json distortion_json(const DistortionMetrics& m);  // cmd_transfer.cpp

namespace {

struct CompareCliOptions {
  std::string patch, base, refs, json;
  std::vector<std::string> methods = {"arap", "biharmonic", "lattice"};
  std::string solver = "cholmod";
  int threads = 0;
  int auto_refs = 0;
  double threshold = SegmentOptions{}.threshold;
};

}  // namespace

void add_compare(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "compare", "run the transfer with several reconstruction methods on the same inputs and "
                 "print one table of time and distortion metrics (docs/metrics.md)");
  auto o = std::make_shared<CompareCliOptions>();
  cmd->add_option("--patch", o->patch, "patch mesh, placed near the base")->required();
  cmd->add_option("--base", o->base, "base mesh")->required();
  auto* refs = cmd->add_option("--refs", o->refs, "placement references (JSON)");
  cmd->add_option("--auto-refs", o->auto_refs, "automatic references: K closest pairs")
      ->excludes(refs);
  cmd->add_option("--methods", o->methods, "reconstruction methods, comma-separated")
      ->delimiter(',')
      ->check(CLI::IsMember(reconstruction_method_names()))
      ->capture_default_str();
  cmd->add_option("--solver", o->solver, "linear solver of every stage")
      ->check(CLI::IsMember(solvers::linear_solver_names()))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "threads (0: hardware, at most 8)")
      ->capture_default_str();
  cmd->add_option("--threshold", o->threshold, "segmentation threshold tau in [0, 1)")
      ->capture_default_str();
  cmd->add_option("--json", o->json, "also write the rows and full metrics as JSON");
  cmd->callback([&run, o] {
    run = [o] {
      const Mesh patch = io::read_mesh(o->patch);
      const Mesh base = io::read_mesh(o->base);
      std::vector<Reference> refs;
      if (!o->refs.empty()) refs = io::read_references(o->refs);
      auto j = manifest_header("compare");
      j["inputs"] = {{"patch", file_entry(o->patch)}, {"base", file_entry(o->base)}};
      if (!o->refs.empty()) j["inputs"]["refs"] = file_entry(o->refs);
      nlohmann::json rows = nlohmann::json::array();
      std::ostringstream table;
      char line[256];
      std::snprintf(line, sizeof line, "%-12s %9s %10s %10s %9s %10s %8s\n", "method", "seconds",
                    "shape_rms", "shape_max", "tilt_max", "rigid_res", "flipped");
      table << line;
      for (const auto& method : o->methods) {
        TransferOptions t;
        t.solver = o->solver;
        t.num_threads = o->threads;
        t.segment.threshold = o->threshold;
        t.reconstruct.method = method;
        if (o->auto_refs > 0) t.fit.auto_references.k = o->auto_refs;
        t.progress = [](const std::string& l) { log("  " + l); };
        log("blend compare: method " + method);
        const auto t0 = std::chrono::steady_clock::now();
        const TransferResult r = transfer(patch, base, refs, t);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        for (const auto& w : r.warnings) log("warning: " + w);
        const DistortionMetrics m = measure_distortion(patch, r.thin_plate.mesh, r.blended,
                                                       r.fit.fitted, r.segmentation, &base);
        std::snprintf(line, sizeof line, "%-12s %9.3f %10.4f %10.4f %9.3f %10.5f %8d\n",
                      method.c_str(), seconds, m.shape_rms, m.shape_max, m.tilt_change_max,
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
                              {"metrics", distortion_json(m)},
                              {"stage_seconds", transfer_seconds_json(r)}};
        if (!r.reconstruction.energy.empty())
          row["reconstruction_energy_final"] = r.reconstruction.energy.back();
        rows.push_back(finite_json(row));
      }
      std::cout << table.str();
      if (!o->json.empty()) {
        j["rows"] = rows;
        io::write_json(o->json, j);
      }
      return kOk;
    };
  });
}

}  // namespace blend::cli
