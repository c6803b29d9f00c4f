// blend fit --patch THINPLATE --base B --out FITTED: stages 3–7 (placement,
// region, parameterization, alignment, mapping) on a thin-plate.
#include <filesystem>

#include "experiments/cli.h"
#include "libblend/pipeline/json.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "io/references.h"
#include "libblend/core/errors.h"
#include "libblend/pipeline/fit.h"

namespace blend::cli {

namespace {

struct FitCliOptions {
  std::string patch, base, refs, out, report, uv_out;
  int auto_refs = 20;
  std::string region = "geodesic";
  int rings = 10;
  double margin = 0.25;
  int max_growths = 4;
  std::string align = "procrustes";
  std::string model = "rigid";
  double stretch = 1.0;
  std::string loss = "squared";
  std::string energy = "arap";
  std::string solver = "cholmod";
};

}  // namespace

// FitOptions from the command-line spellings (see blend fit --help). Throws
// InvalidInput for inconsistent choices (a stretch model without --align
// ceres).
FitOptions fit_options_from(const std::string& region, int rings, double margin, int max_growths,
                            const std::string& align, const std::string& model, double stretch,
                            const std::string& loss, const std::string& energy,
                            const std::string& solver, int auto_refs) {
  FitOptions o;
  o.auto_references.k = auto_refs;
  o.region.method = region == "rings" ? RegionMethod::Rings : RegionMethod::Geodesic;
  o.region.rings = rings;
  o.geodesic_margin = margin;
  o.max_growths = max_growths;
  o.align_method = align == "ceres" ? AlignMethod::Ceres : AlignMethod::Procrustes;
  o.align.model = model == "scale"     ? solvers::AlignModel::scale
                  : model == "stretch" ? solvers::AlignModel::stretch
                  : model == "warp"    ? solvers::AlignModel::warp
                                       : solvers::AlignModel::rigid;
  o.align.stretch_weight = stretch;
  o.align.loss = loss == "huber"    ? solvers::AlignLoss::huber
                 : loss == "cauchy" ? solvers::AlignLoss::cauchy
                                    : solvers::AlignLoss::squared;
  o.parameterize.arap.energy = energy == "symmetric-dirichlet"
                                   ? solvers::ParamEnergy::symmetric_dirichlet
                                   : solvers::ParamEnergy::arap;
  o.parameterize.arap.backend = solver;
  if (model != "rigid" && align != "ceres")
    throw InvalidInput("--model " + model + " needs --align ceres");
  return o;
}

void add_fit(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "fit", "fit a thin-plate onto a base: placement, region, ARAP unfolding, alignment, mapping");
  auto o = std::make_shared<FitCliOptions>();
  cmd->add_option("--patch", o->patch, "thin-plate mesh (a topological disk)")->required();
  cmd->add_option("--base", o->base, "base mesh")->required();
  cmd->add_option("-o,--out", o->out, "fitted thin-plate output mesh")->required();
  cmd->add_option("--refs", o->refs, "placement references (JSON; see docs/fitting.md)");
  cmd->add_option("--auto-refs", o->auto_refs, "number of automatic closest-pair references")
      ->capture_default_str();
  cmd->add_option("--region", o->region, "region method")
      ->check(CLI::IsMember({"rings", "geodesic"}))
      ->capture_default_str();
  cmd->add_option("--rings", o->rings, "rings: starting ring count")->capture_default_str();
  cmd->add_option("--margin", o->margin, "geodesic: radius margin over the thin-plate's extent")
      ->capture_default_str();
  cmd->add_option("--max-growths", o->max_growths, "automatic region growths at most")
      ->capture_default_str();
  cmd->add_option("--align", o->align, "alignment")
      ->check(CLI::IsMember({"procrustes", "ceres"}))
      ->capture_default_str();
  cmd->add_option("--model", o->model, "ceres: transform model")
      ->check(CLI::IsMember({"rigid", "scale", "stretch", "warp"}))
      ->capture_default_str();
  cmd->add_option("--stretch", o->stretch, "ceres: stretch-penalty weight (0 = free)")
      ->capture_default_str();
  cmd->add_option("--loss", o->loss, "ceres: loss on the references")
      ->check(CLI::IsMember({"squared", "huber", "cauchy"}))
      ->capture_default_str();
  cmd->add_option("--energy", o->energy, "parameterization energy")
      ->check(CLI::IsMember({"arap", "symmetric-dirichlet"}))
      ->capture_default_str();
  cmd->add_option("--solver", o->solver, "linear solver backend")
      ->check(linear_solver_check())
      ->capture_default_str();
  cmd->add_option("--report", o->report, "write a JSON report");
  cmd->add_option("--uv-out", o->uv_out, "directory for the two UV meshes (patch-uv.obj, region-uv.obj)");
  cmd->callback([&run, o] {
    run = [o] {
      const FitOptions fo =
          fit_options_from(o->region, o->rings, o->margin, o->max_growths, o->align, o->model,
                           o->stretch, o->loss, o->energy, o->solver, o->auto_refs);
      const Mesh plate = io::read_mesh(o->patch);
      const Mesh base = io::read_mesh(o->base);
      std::vector<Reference> refs;
      if (!o->refs.empty()) refs = io::read_references(o->refs);
      log("fit: " + std::to_string(plate.n_vertices()) + " thin-plate vertices onto " +
          std::to_string(base.n_vertices()) + " base vertices");
      const FitResult r = fit_thin_plate(plate, base, refs, fo);
      io::write_mesh(r.fitted, o->out);
      if (!o->uv_out.empty()) {
        std::filesystem::create_directories(o->uv_out);
        io::write_mesh(uv_mesh(r.patch_flipped ? reversed_faces(plate) : plate, r.aligned_uv),
                       std::filesystem::path(o->uv_out) / "patch-uv.obj");
        io::write_mesh(uv_mesh(r.region.mesh, r.region_uv.uv),
                       std::filesystem::path(o->uv_out) / "region-uv.obj");
      }
      log("  region: " + std::to_string(r.region.mesh.n_vertices()) + " vertices, " +
          std::to_string(r.region_growths) + " growths; alignment rms " +
          std::to_string(r.alignment.rms) + "; " + std::to_string(r.seconds.total) + " s");
      if (r.patch_flipped) log("  the patch's normals faced away from the base: faces reversed");
      if (!o->report.empty()) {
        nlohmann::json j = manifest_header("fit");
        j["inputs"] = {file_entry(o->patch), file_entry(o->base)};
        if (!o->refs.empty()) j["inputs"].push_back(file_entry(o->refs));
        j["options"] = finite_json(fo);
        j["fit"] = finite_json(r);
        j["outputs"] = {file_entry(o->out)};
        io::write_json(o->report, j);
      }
      return kOk;
    };
  });
}

}  // namespace blend::cli
