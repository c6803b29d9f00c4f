// blend figures --out DIR [--only NAME[,NAME...]] [--list] [--quick]
//               [--data DIR] [--threads N] [--case BASE/PATCH/METHOD/SPLIT ...]
// The paper's figures and the results table from generated data with fixed
// seeds (experiments/figures.h, docs/figures.md).
#include <iostream>

#include "experiments/cli.h"
#include "experiments/figures.h"
#include "libblend/core/errors.h"

namespace blend::cli {

namespace {

struct FiguresCliOptions {
  std::string out;
  std::vector<std::string> only;
  std::vector<std::string> cases;
  std::string data;
  bool list = false;
  bool quick = false;
  int threads = 1;
};

}  // namespace

void add_figures(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "figures", "regenerate the paper's figures (PNG, meshes, CSV) and the results table");
  auto o = std::make_shared<FiguresCliOptions>();
  cmd->add_option("-o,--out", o->out, "output directory (one sub-directory per figure)");
  cmd->add_option("--only", o->only, "figure names, comma-separated (see --list)")
      ->delimiter(',');
  cmd->add_option("--case", o->cases,
                  "table_results: only this row, BASE/PATCH/METHOD/SPLIT (repeatable; e.g. "
                  "plane/bumps/arap/whole)");
  cmd->add_flag("--list", o->list, "print the figure names and exit");
  cmd->add_flag("--quick", o->quick, "coarser meshes and smaller images (for tests)");
  cmd->add_option("--data", o->data,
                  "directory with fandisk.obj (default: $BLEND_DATA, else <source>/../shared/data)");
  cmd->add_option("--threads", o->threads, "threads of the transfer stages (results do not "
                                           "depend on it)")
      ->capture_default_str();
  cmd->callback([&run, o, cmd] {
    run = [o, cmd] {
      if (o->list) {
        for (const auto& f : figures::figure_list())
          std::cout << f.name << "  (paper " << f.paper << ")  " << f.title << "\n";
        return kOk;
      }
      if (o->out.empty()) throw InvalidInput("figures: --out DIR is required (or --list)");
      figures::FiguresOptions fo;
      fo.out = o->out;
      fo.only = o->only;
      fo.data_dir = o->data.empty() ? figures::default_data_dir() : std::filesystem::path(o->data);
      fo.quick = o->quick;
      fo.threads = o->threads;
      fo.table_cases = o->cases;
      std::string line = "blend figures --out " + o->out;
      if (!o->only.empty()) {
        line += " --only ";
        for (size_t i = 0; i < o->only.size(); ++i) line += (i ? "," : "") + o->only[i];
      }
      if (o->quick) line += " --quick";
      if (!o->data.empty()) line += " --data " + o->data;
      line += " --threads " + std::to_string(o->threads);
      for (const auto& c : o->cases) line += " --case " + c;
      (void)cmd;
      figures::run_figures(fo, line);
      log("wrote " + (fo.out / "manifest.json").string());
      return kOk;
    };
  });
}

}  // namespace blend::cli
