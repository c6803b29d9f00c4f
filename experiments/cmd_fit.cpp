// blend fit --patch THINPLATE --base B --out FITTED: stages 3–7 (placement,
// region, parameterization, alignment, mapping) on a thin-plate.
#include <filesystem>

#include "experiments/cli.h"
#include "experiments/transfer_flags.h"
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
  TransferFlags flags;  // the fit's part of the shared group
};

}  // namespace

void add_fit(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "fit", "fit a thin-plate onto a base: placement, region, ARAP unfolding, alignment, mapping");
  auto o = std::make_shared<FitCliOptions>();
  cmd->add_option("--patch", o->patch, "thin-plate mesh (a topological disk)")->required();
  cmd->add_option("--base", o->base, "base mesh")->required();
  cmd->add_option("-o,--out", o->out, "fitted thin-plate output mesh")->required();
  cmd->add_option("--refs", o->refs, "placement references (JSON; see docs/fitting.md)");
  o->flags.add_to(cmd, TransferFlags::Scope::fit);
  cmd->add_option("--report", o->report, "write a JSON report");
  cmd->add_option("--uv-out", o->uv_out, "directory for the two UV meshes (patch-uv.obj, region-uv.obj)");
  cmd->callback([&run, o] {
    run = [o] {
      const FitOptions fo = resolve(o->flags.options()).fit;
      const Mesh plate = read_input(o->patch, "patch", o->flags.repair());
      const Mesh base = read_input(o->base, "base", o->flags.repair());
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
      for (const auto& w : r.warnings) log("warning: " + w);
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
