#pragma once
// blend figures: the paper's figures and the results table regenerated from
// generated data with fixed seeds, by one command.
//
//   blend figures --out DIR [--only NAME[,NAME...]] [--list] [--quick]
//                 [--data DIR] [--threads N]
//
// Every figure NAME writes DIR/NAME/{NAME.png, *.ply, NAME.csv}; the results
// table writes DIR/table_results/{results.md, results.csv}. DIR/manifest.json
// records the version, the command line, each figure's options, seeds,
// inputs (with content hashes), outputs (with hashes) and wall times;
// DIR/timings.csv holds the same wall times. No timing enters a figure or
// result CSV, so the same command twice gives byte-identical CSVs.
// docs/figures.md describes each figure.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace blend::cli::figures {

struct FiguresOptions {
  std::filesystem::path out;          ///< output directory (created)
  std::vector<std::string> only;      ///< figure names; empty: all
  /// Directory holding fandisk.obj; empty or missing: the fandisk rows of
  /// the table say "skipped: fandisk.obj not found".
  std::filesystem::path data_dir;
  bool quick = false;  ///< coarser meshes and smaller images (tests)
  int threads = 1;     ///< threads of the transfer stages (results do not depend on it)
  /// table_results: only these rows, each "BASE/PATCH/METHOD/SPLIT" (e.g.
  /// "plane/bumps/arap/whole"), in the table's own order; empty: every row.
  /// One study case of the workflow (docs/studies.md) is one such row.
  std::vector<std::string> table_cases;
};

/// One entry of the registry.
struct FigureInfo {
  std::string name;   ///< e.g. "fig04_biharmonic"
  std::string paper;  ///< the paper's figure numbers, e.g. "4" or "9-12"
  std::string title;  ///< one line
};

/// The registry, in run order.
std::vector<FigureInfo> figure_list();

/// $BLEND_DATA when it is a directory, else <source dir>/../shared/data when
/// it exists, else empty.
std::filesystem::path default_data_dir();

/// Runs the selected figures (every one when options.only is empty) and
/// writes DIR/manifest.json and DIR/timings.csv; returns the manifest.
/// Throws InvalidInput for an unknown name (the message lists the names),
/// a non-positive thread count, an empty output path, or a table case that
/// names no row; a figure's own
/// failure propagates with the figure's name in front of the message.
nlohmann::json run_figures(const FiguresOptions& options, const std::string& command_line);

}  // namespace blend::cli::figures
