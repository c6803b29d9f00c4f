// The results table of `blend figures`: reconstruction methods × patches ×
// bases with the distortion metrics of libblend/analysis/metrics.h (docs/metrics.md),
// as results.csv (every column) and results.md (the main columns and a
// summary of ARAP's tilt against biharmonic's). Run times are a column of
// results.md (and in DIR/timings.csv and the manifest), never of
// results.csv, so that CSV is identical between runs.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "experiments/figures_support.h"
#include "io/atomic_file.h"
#include "libblend/core/errors.h"
#include "libblend/core/surface_tree.h"

namespace blend::cli::figures {

namespace {

const std::vector<std::string> kMethods = {"arap", "biharmonic", "lattice"};

const std::vector<std::string> kColumns = {
    "base", "patch", "method", "split", "status", "patch_vertices", "base_vertices", "feature_vertices",
    "feature_components", "tilt_change_max_deg", "tilt_change_mean_deg", "shape_rms", "shape_max",
    "rigid_residual_max", "rigid_residual_mean", "edge_ratio_p05", "edge_ratio_p95",
    "area_ratio_p05", "area_ratio_p95", "support_flipped_faces", "arap_energy_per_area",
    "base_distance_rms_rel", "base_distance_max_rel", "flipped_faces", "iterations", "converged",
    "height_error_max", "height_error_mean"};

// Markdown columns: (header, CSV column).
const std::vector<std::pair<std::string, std::string>> kMarkdown = {
    {"base", "base"},
    {"patch", "patch"},
    {"method", "method"},
    {"split", "split"},
    {"height err. max", "height_error_max"},
    {"height err. mean", "height_error_mean"},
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

/// Per generated feature: its apex (the vertex of largest |height|) on P′,
/// its distance to the base surface against that |height|, over the
/// feature's |amplitude|. Max and mean over the features.
std::pair<double, double> feature_height_errors(const synth::Patch& p, const Mesh& blended,
                                                const SurfaceTree& base) {
  std::vector<int> apex(p.features.size(), -1);
  for (size_t i = 0; i < p.feature_id.size(); ++i) {
    const int f = p.feature_id[i];
    if (f < 0) continue;
    int& a = apex[static_cast<size_t>(f)];
    if (a < 0 || std::abs(p.height[i]) > std::abs(p.height[static_cast<size_t>(a)])) a = static_cast<int>(i);
  }
  const auto X = points(blended);
  double worst = 0.0, sum = 0.0;
  int n = 0;
  for (size_t f = 0; f < apex.size(); ++f) {
    const double amplitude = std::abs(p.features[f].amplitude);
    if (apex[f] < 0 || amplitude == 0.0) continue;
    const double h = std::sqrt(base.squared_distance(X.row(apex[f]).transpose()));
    const double e = std::abs(h - std::abs(p.height[static_cast<size_t>(apex[f])])) / amplitude;
    worst = std::max(worst, e);
    sum += e;
    ++n;
  }
  return {worst, n > 0 ? sum / n : 0.0};
}

// The row key of FiguresOptions::table_cases.
std::string row_key(BaseKind b, PatchKind p, const std::string& method, bool paper) {
  return std::string(name_of(b)) + "/" + name_of(p) + "/" + method + "/" +
         (paper ? "paper" : "whole");
}

// The selected rows (every row when `cases` is empty); InvalidInput names a
// case that is no row, before any transfer runs.
std::set<std::string> selected_rows(const std::vector<std::string>& cases) {
  std::set<std::string> all;
  for (BaseKind b : all_bases())
    for (PatchKind p : all_patches())
      for (bool paper : {false, true})
        for (const auto& m : kMethods) all.insert(row_key(b, p, m, paper));
  if (cases.empty()) return all;
  for (const auto& c : cases)
    if (!all.count(c))
      throw InvalidInput("--case '" + c + "' is no row of the results table: BASE/PATCH/METHOD/"
                         "SPLIT with BASE plane|cylinder|blade|fandisk, PATCH "
                         "bumps|scratches|cages|noise, METHOD arap|biharmonic|lattice, SPLIT "
                         "whole|paper");
  return {cases.begin(), cases.end()};
}

}  // namespace

void table_results(Context& ctx, FigureRecord& rec) {
  const std::set<std::string> rows = selected_rows(ctx.options().table_cases);
  rec.options = {{"methods", kMethods},
                 {"splits", {"whole (defaults)", "paper (the paper's split and ARAP)"}},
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
      bool any = false;
      for (bool paper : {false, true})
        for (const auto& m : kMethods) any = any || rows.count(row_key(b, p, m, paper));
      if (!any) continue;
      if (!ctx.has_base(b)) {
        for (bool paper : {false, true})
          for (const auto& m : kMethods) {
            if (!rows.count(row_key(b, p, m, paper))) continue;
            std::vector<std::string> row(kColumns.size(), "");
            row[0] = name_of(b), row[1] = name_of(p), row[2] = m, row[3] = paper ? "paper" : "whole";
            row[4] = "skipped: fandisk.obj not found";
            csv.add(row);
            seconds.emplace_back();
          }
        continue;
      }
      const Scene& s = ctx.scene(p, b);
      scenes[key] = s.description;
      rec.seeds[key] = s.description["patch"]["seed"];
      const SurfaceTree base_tree(s.base);
      for (bool paper : {false, true})
      for (const auto& m : kMethods) {
        if (!rows.count(row_key(b, p, m, paper))) continue;
        std::vector<std::string> row(kColumns.size(), "");
        std::map<std::string, size_t> at;
        for (size_t i = 0; i < kColumns.size(); ++i) at[kColumns[i]] = i;
        auto put = [&](const std::string& c, const std::string& v) { row[at.at(c)] = v; };
        put("base", name_of(b));
        put("patch", name_of(p));
        put("method", m);
        put("split", paper ? "paper" : "whole");
        put("patch_vertices", cell(static_cast<int>(s.patch.mesh.n_vertices())));
        put("base_vertices", cell(static_cast<int>(s.base.n_vertices())));
        std::string secs;
        try {
          const MethodRun& r = ctx.run(p, b, m, paper);
          const auto& d = r.metrics;
          const auto& rr = r.result.reconstruction;
          put("status", "ok");
          put("feature_vertices", cell(static_cast<int>(r.result.segmentation.feature.size())));
          put("feature_components", cell(static_cast<int>(d.components.size())));
          put("tilt_change_max_deg", cell(d.tilt_change_max));
          put("tilt_change_mean_deg", cell(d.tilt_change_mean));
          put("shape_rms", cell(d.shape_rms));
          put("shape_max", cell(d.shape_max));
          put("rigid_residual_max", cell(d.rigid_residual_max));
          put("rigid_residual_mean", cell(d.rigid_residual_mean));
          put("edge_ratio_p05", cell(d.stretch.edge_ratio[1]));
          put("edge_ratio_p95", cell(d.stretch.edge_ratio[3]));
          put("area_ratio_p05", cell(d.stretch.area_ratio[1]));
          put("area_ratio_p95", cell(d.stretch.area_ratio[3]));
          put("support_flipped_faces", cell(d.stretch.flipped_faces));
          put("arap_energy_per_area", cell(r.arap_energy));
          put("base_distance_rms_rel", cell(d.base.rms_relative));
          put("base_distance_max_rel", cell(d.base.max_relative));
          put("flipped_faces", cell(rr.flipped_faces));
          put("iterations", cell(rr.iterations));
          put("converged", cell(rr.converged));
          const auto [hmax, hmean] = feature_height_errors(s.patch, r.result.blended, base_tree);
          put("height_error_max", cell(hmax));
          put("height_error_mean", cell(hmean));
          char buf[32];
          std::snprintf(buf, sizeof buf, "%.2f", r.seconds);
          secs = buf;
        } catch (const Error& e) {
          put("status", std::string("failed: ") + e.what());
        } catch (const SolverError& e) {
          put("status", std::string("failed: ") + e.what());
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
      if (v == "nan") v = "-";  // no component with an axis (docs/metrics.md)
      md << " " << v << " |";
    }
    md << " " << seconds[r] << " |\n";
  }
  // Summary: ARAP's max and mean tilt against biharmonic's, per base.
  md << "\n## ARAP vs biharmonic tilt (default split; patches whose components have an axis)\n\n| base | patches where ARAP's max tilt < "
        "biharmonic's | ARAP's mean tilt < biharmonic's |\n|---|---|---|\n";
  for (BaseKind b : all_bases()) {
    int n = 0, max_lower = 0, mean_lower = 0;
    std::string which_max, which_mean;
    for (PatchKind p : all_patches()) {
      const std::vector<std::string>* ra = nullptr;
      const std::vector<std::string>* rb = nullptr;
      for (const auto& row : csv.rows())
        if (row[0] == name_of(b) && row[1] == name_of(p) && row[col["status"]] == "ok" &&
            row[col["split"]] == "whole") {
          if (row[2] == "arap") ra = &row;
          if (row[2] == "biharmonic") rb = &row;
        }
      if (!ra || !rb) continue;
      const size_t tmax = col["tilt_change_max_deg"], tmean = col["tilt_change_mean_deg"];
      const double am = std::stod((*ra)[tmax]), bm = std::stod((*rb)[tmax]);
      const double aa = std::stod((*ra)[tmean]), ba = std::stod((*rb)[tmean]);
      if (std::isnan(am) || std::isnan(bm)) continue;  // no component with an axis
      ++n;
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
