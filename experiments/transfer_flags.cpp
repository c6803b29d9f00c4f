#include "experiments/transfer_flags.h"

#include <map>

#include "io/json_io.h"
#include "libblend/core/errors.h"
#include "libblend/pipeline/json.h"

namespace blend::cli {

namespace {

std::map<std::string, std::string>& flag_table() {
  static std::map<std::string, std::string> table;
  return table;
}

nlohmann::json::json_pointer pointer(const std::string& path) {
  std::string p = "/" + path;
  for (char& c : p)
    if (c == '.') c = '/';
  return nlohmann::json::json_pointer(p);
}

}  // namespace

std::string flag_for_option(const std::string& path) {
  const auto it = flag_table().find(path);
  return it == flag_table().end() ? std::string() : it->second;
}

void rethrow_with_flag(const InvalidOption& e) {
  const std::string flag = flag_for_option(e.option());
  if (flag.empty()) throw e;
  throw InvalidInput(flag + " (" + e.option() + "): " + e.reason());
}

template <typename T>
CLI::Option* TransferFlags::bind(CLI::App* cmd, const std::string& flag, const std::string& path,
                                 const std::string& help) {
  static const nlohmann::json defaults = TransferOptions{};
  auto value = std::make_shared<T>(defaults.at(pointer(path)).get<T>());
  CLI::Option* opt = cmd->add_option(flag, *value, help + " [" + path + "]")->capture_default_str();
  flags_.push_back({opt, path, [value] { return nlohmann::json(*value); }});
  flag_table()[path] = flag;
  return opt;
}

// The fit stages' flags (placement, region, parameterization, alignment).
void TransferFlags::add_fit_flags(CLI::App* cmd) {
  bind<int>(cmd, "--auto-refs", "fit.auto_references.k", "number of automatic references");
  bind<std::string>(cmd, "--ref-strategy", "fit.auto_references.strategy",
                    "automatic references: spread (surface points over the contact footprint) "
                    "or closest (the paper's closest vertex pairs)")
      ->check(CLI::IsMember({"spread", "closest"}));
  bind<double>(cmd, "--ref-band", "fit.auto_references.band",
               "spread: distance band above the closest pair, fraction of the patch diagonal");
  bind<std::string>(cmd, "--region", "fit.region.method", "region method: geodesic or rings")
      ->check(CLI::IsMember({"geodesic", "rings"}));
  bind<int>(cmd, "--rings", "fit.region.rings", "rings: starting ring count");
  bind<double>(cmd, "--margin", "fit.geodesic_margin",
               "geodesic without footprint: radius margin over the thin-plate's extent");
  bind<double>(cmd, "--footprint-margin", "fit.footprint_margin",
               "geodesic: ball radius around each footprint vertex, fraction of the patch "
               "diagonal");
  bind<int>(cmd, "--max-growths", "fit.max_growths", "region growths at most");
  bind<double>(cmd, "--project-outside", "fit.project_outside",
               "share of thin-plate vertices that may stay outside the largest region and snap "
               "onto its rim (0: fail with 'cannot fit' instead)");
  bind<std::string>(cmd, "--energy", "fit.parameterize.arap.energy",
                    "parameterization energy: arap, symmetric-dirichlet or arap-barrier")
      ->check(CLI::IsMember({"arap", "symmetric-dirichlet", "arap-barrier"}));
  bind<std::string>(cmd, "--align", "fit.align_method",
                    "alignment: procrustes (rigid, closed form) or ceres (--model)")
      ->check(CLI::IsMember({"procrustes", "ceres"}));
  bind<std::string>(cmd, "--model", "fit.align.model",
                    "ceres: rigid, scale, stretch or warp")
      ->check(CLI::IsMember({"rigid", "scale", "stretch", "warp"}));
  bind<double>(cmd, "--stretch", "fit.align.stretch_weight",
               "ceres: stretch-penalty weight (0: free)");
  bind<std::string>(cmd, "--loss", "fit.align.loss", "ceres: loss on the references: squared, "
                                                     "huber or cauchy")
      ->check(CLI::IsMember({"squared", "huber", "cauchy"}));
}

void TransferFlags::add_to(CLI::App* cmd, Scope scope) {
  scope_ = scope;
  cmd->add_option("--options", *options_file_,
                  scope == Scope::fit
                      ? "FitOptions as JSON (e.g. a fit report's \"options\"); flags override it"
                      : "TransferOptions as JSON (e.g. a report's \"options\"); flags override "
                        "it");
  if (scope == Scope::transfer)
    bind<std::string>(cmd, "--method", "reconstruct.method",
                      "reconstruction method (any registered name)");
  // "auto": each stage's own default backend (the empty string in the library).
  {
    auto value = std::make_shared<std::string>("auto");
    CLI::Option* opt =
        cmd->add_option("--solver", *value,
                        "linear solver of every stage, any registered backend; auto: each "
                        "stage's default [solver]")
            ->capture_default_str();
    flags_.push_back({opt, "solver", [value] {
                        return nlohmann::json(*value == "auto" ? std::string() : *value);
                      }});
    flag_table()["solver"] = "--solver";
  }
  bind<int>(cmd, "--threads", "num_threads", "threads (0: hardware, at most 8)");
  cmd->add_flag("--repair", *repair_,
                "repair the input meshes first (blend repair's defaults; docs/repair.md), "
                "logging every change");
  add_fit_flags(cmd);
  if (scope == Scope::fit) return;
  cmd->add_flag("--strict", *strict_,
                "a failed quality gate (docs/quality-gates.md) is an error: exit code 7, no mesh "
                "written");
  bind<double>(cmd, "--threshold", "segment.threshold", "segmentation threshold tau in [0, 1)");
  bind<int>(cmd, "--dilate", "segment.dilate", "rings of feature dilation");
  bind<std::string>(cmd, "--split", "segment.split",
                    "split: height (one height refinement), whole (features grown into their "
                    "tails until the fill stays flat), paper (the score alone)")
      ->check(CLI::IsMember({"whole", "height", "paper"}));
  bind<int>(cmd, "--max-iterations", "reconstruct.arap.max_iterations", "ARAP iterations at most");
  bind<double>(cmd, "--tolerance", "reconstruct.arap.tolerance",
               "ARAP relative energy change to stop");
  bind<int>(cmd, "--anderson", "reconstruct.arap.anderson",
            "ARAP Anderson acceleration history (0: plain local-global)");
  bind<std::string>(cmd, "--arap-init", "reconstruct.arap_initial_guess",
                    "ARAP initial guess: detail (P's detail in the thin-plate's frames), biharmonic, fitted, rest");
  bind<double>(cmd, "--tail-anchor", "reconstruct.tail_anchor_fraction",
               "ARAP holds feature vertices below this fraction of their peak at the detail "
               "carried by the fitted thin-plate (0: the paper's ARAP)");
  bind<double>(cmd, "--lattice-ratio", "reconstruct.lattice.ratio",
               "lattice size as a fraction of the patch vertices");
  bind<std::string>(cmd, "--blend", "reconstruct.blend",
                    "boundary blending: auto (when features touch the boundary), on, off");
  bind<double>(cmd, "--blend-width", "reconstruct.blend_width",
               "blending band width relative to the patch's bounding-box diagonal");
  cmd->add_option("--param", *params_,
                                   "method parameter NAME=VALUE (repeatable) [reconstruct.parameters]");
  flag_table()["reconstruct.parameters"] = "--param";
}

TransferOptions TransferFlags::options() const {
  nlohmann::json j = TransferOptions{};
  try {
    if (!options_file_->empty()) {
      if (scope_ == Scope::fit)
        j["fit"].merge_patch(io::read_json(*options_file_));
      else
        j.merge_patch(io::read_json(*options_file_));
    }
    for (const Flag& f : flags_)
      if (f.option->count() > 0) j[pointer(f.path)] = f.value();
    for (const auto& p : *params_) {
      const auto eq = p.find('=');
      if (eq == std::string::npos || eq == 0)
        throw InvalidOption("reconstruct.parameters", "expects NAME=VALUE, got '" + p + "'");
      double v = 0.0;
      try {
        size_t used = 0;
        v = std::stod(p.substr(eq + 1), &used);
        if (used != p.size() - eq - 1) throw std::invalid_argument(p);
      } catch (const std::logic_error&) {
        throw InvalidOption("reconstruct.parameters", p + ": the value is not a number");
      }
      j["reconstruct"]["parameters"][p.substr(0, eq)] = v;
    }
    TransferOptions t = j.get<TransferOptions>();
    validate(t);
    return t;
  } catch (const InvalidOption& e) {
    rethrow_with_flag(e);
  }
}

}  // namespace blend::cli
