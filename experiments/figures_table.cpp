// The results table of `blend figures`: reconstruction methods × patches ×
// bases with the distortion metrics of libblend/analysis/metrics.h (docs/metrics.md),
// as results.csv (every column) and results.md (the main columns and a
// summary of ARAP's tilt against biharmonic's). Run times are a column of
// results.md (and in DIR/timings.csv and the manifest), never of
// results.csv, so that CSV is identical between runs.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <cstdio>
#include <map>
#include <sstream>

#include "experiments/figures_support.h"
#include "io/atomic_file.h"
#include "libblend/core/errors.h"

namespace blend::cli::figures {

namespace {

const std::vector<std::string> kMethods = {"arap", "biharmonic", "lattice"};

const std::vector<std::string> kColumns = {
    "base", "patch", "method", "status", "patch_vertices", "base_vertices", "feature_vertices",
    "feature_components", "tilt_change_max_deg", "tilt_change_mean_deg", "shape_rms", "shape_max",
    "rigid_residual_max", "rigid_residual_mean", "edge_ratio_p05", "edge_ratio_p95",
    "area_ratio_p05", "area_ratio_p95", "support_flipped_faces", "arap_energy_per_area",
    "base_distance_rms_rel", "base_distance_max_rel", "flipped_faces", "iterations", "converged"};

// Markdown columns: (header, CSV column).
const std::vector<std::pair<std::string, std::string>> kMarkdown = {
    {"base", "base"},
    {"patch", "patch"},
    {"method", "method"},
    {"tilt max (°)", "tilt_change_max_deg"},
    {"tilt mean (°)", "tilt_change_mean_deg"},
    {"shape RMS", "shape_rms"},
    {"shape max", "shape_max"},
    {"rigid res. max", "rigid_residual_max"},
    {"edge ratio p05–p95", "edge_ratio"},
    {"ARAP energy / area", "arap_energy_per_area"},
    {"dist. to base (max/diag)", "base_distance_max_rel"},
    {"flipped", "flipped_faces"},
};

}  // namespace

void table_results(Context& ctx, FigureRecord& rec) {
  rec.options = {{"methods", kMethods},
                 {"patches", {"bumps", "scratches", "cages", "noise"}},
                 {"bases", {"plane", "cylinder", "blade", "fandisk"}},
                 {"references", "automatic: 20 closest thin-plate/base vertex pairs"},
                 {"solver", "cholmod"},
                 {"threads", ctx.options().threads}};
  Csv csv(kColumns);
  std::vector<std::string> seconds;  // per csv row: transfer + metrics wall time, or ""
  nlohmann::json scenes = nlohmann::json::object();
  for (BaseKind b : all_bases()) {
    for (PatchKind p : all_patches()) {
      const std::string key = std::string(name_of(p)) + "/" + name_of(b);
      if (!ctx.has_base(b)) {
        for (const auto& m : kMethods) {
          std::vector<std::string> row(kColumns.size(), "");
          row[0] = name_of(b), row[1] = name_of(p), row[2] = m;
          row[3] = "skipped: fandisk.obj not found";
          csv.add(row);
          seconds.emplace_back();
        }
        continue;
      }
      const Scene& s = ctx.scene(p, b);
      scenes[key] = s.description;
      rec.seeds[key] = s.description["patch"]["seed"];
      for (const auto& m : kMethods) {
        std::vector<std::string> row(kColumns.size(), "");
        row[0] = name_of(b), row[1] = name_of(p), row[2] = m;
        row[4] = cell(static_cast<int>(s.patch.mesh.n_vertices()));
        row[5] = cell(static_cast<int>(s.base.n_vertices()));
        std::string secs;
        try {
          const MethodRun& r = ctx.run(p, b, m);
          const auto& d = r.metrics;
          const auto& rr = r.result.reconstruction;
          row[3] = "ok";
          row[6] = cell(static_cast<int>(r.result.segmentation.feature.size()));
          row[7] = cell(static_cast<int>(d.components.size()));
          row[8] = cell(d.tilt_change_max);
          row[9] = cell(d.tilt_change_mean);
          row[10] = cell(d.shape_rms);
          row[11] = cell(d.shape_max);
          row[12] = cell(d.rigid_residual_max);
          row[13] = cell(d.rigid_residual_mean);
          row[14] = cell(d.stretch.edge_ratio[1]);
          row[15] = cell(d.stretch.edge_ratio[3]);
          row[16] = cell(d.stretch.area_ratio[1]);
          row[17] = cell(d.stretch.area_ratio[3]);
          row[18] = cell(d.stretch.flipped_faces);
          row[19] = cell(r.arap_energy);
          row[20] = cell(d.base.rms_relative);
          row[21] = cell(d.base.max_relative);
          row[22] = cell(rr.flipped_faces);
          row[23] = cell(rr.iterations);
          row[24] = cell(rr.converged);
          char buf[32];
          std::snprintf(buf, sizeof buf, "%.2f", r.seconds);
          secs = buf;
        } catch (const Error& e) {
          row[3] = std::string("failed: ") + e.what();
        } catch (const SolverError& e) {
          row[3] = std::string("failed: ") + e.what();
        }
        csv.add(row);
        seconds.push_back(secs);
      }
    }
  }
  rec.inputs["scenes"] = scenes;
  if (const auto f = ctx.fandisk_path()) rec.inputs["fandisk"] = file_entry(*f);
  csv.write(rec.dir / "results.csv");

  // Markdown: the main columns, then the ARAP-vs-biharmonic tilt summary.
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < kColumns.size(); ++i) col[kColumns[i]] = i;
  std::ostringstream md;
  md << "# Results: reconstruction methods x patches x bases\n\n"
     << "Generated by `blend figures` (" << (ctx.quick() ? "--quick, " : "")
     << "fixed seeds; automatic references; cholmod). Metrics: docs/metrics.md; "
        "every column is in results.csv; time = wall seconds of the transfer and its "
        "metrics on this run (also in ../timings.csv).\n\n|";
  for (const auto& [h, c] : kMarkdown) md << " " << h << " |";
  md << " time (s) |\n|";
  for (size_t i = 0; i < kMarkdown.size() + 1; ++i) md << (i < 3 ? "---|" : "---:|");
  md << "\n";
  for (size_t r = 0; r < csv.rows().size(); ++r) {
    const auto& row = csv.rows()[r];
    md << "|";
    const bool ok = row[col["status"]] == "ok";
    for (const auto& [h, c] : kMarkdown) {
      std::string v;
      if (c == "edge_ratio") v = ok ? row[col["edge_ratio_p05"]] + "–" + row[col["edge_ratio_p95"]] : "";
      else v = row[col[c]];
      if (!ok && c == "tilt_change_max_deg") v = row[col["status"]];
      md << " " << v << " |";
    }
    md << " " << seconds[r] << " |\n";
  }
  // Summary: ARAP's max and mean tilt against biharmonic's, per base.
  md << "\n## ARAP vs biharmonic tilt\n\n| base | patches where ARAP's max tilt < "
        "biharmonic's | ARAP's mean tilt < biharmonic's |\n|---|---|---|\n";
  for (BaseKind b : all_bases()) {
    int n = 0, max_lower = 0, mean_lower = 0;
    std::string which_max, which_mean;
    for (PatchKind p : all_patches()) {
      const std::vector<std::string>* ra = nullptr;
      const std::vector<std::string>* rb = nullptr;
      for (const auto& row : csv.rows())
        if (row[0] == name_of(b) && row[1] == name_of(p) && row[3] == "ok") {
          if (row[2] == "arap") ra = &row;
          if (row[2] == "biharmonic") rb = &row;
        }
      if (!ra || !rb) continue;
      ++n;
      const double am = std::stod((*ra)[8]), bm = std::stod((*rb)[8]);
      const double aa = std::stod((*ra)[9]), ba = std::stod((*rb)[9]);
      if (am < bm) ++max_lower, which_max += std::string(which_max.empty() ? "" : ", ") + name_of(p);
      if (aa < ba) ++mean_lower, which_mean += std::string(which_mean.empty() ? "" : ", ") + name_of(p);
    }
    md << "| " << name_of(b) << " | ";
    if (n == 0) {
      md << "skipped | skipped |\n";
      continue;
    }
    md << max_lower << " of " << n << (which_max.empty() ? "" : " (" + which_max + ")") << " | "
       << mean_lower << " of " << n << (which_mean.empty() ? "" : " (" + which_mean + ")")
       << " |\n";
  }
  io::write_text_atomic(rec.dir / "results.md", md.str());
}

}  // namespace blend::cli::figures
