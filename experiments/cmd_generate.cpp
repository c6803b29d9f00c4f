// blend generate KIND --out FILE: deterministic synthetic bases and patches.
#include "experiments/cli.h"
#include "experiments/synth_cli.h"
#include "io/mesh_io.h"
#include "libblend/core/errors.h"

namespace blend::cli {

void add_generate(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "generate",
      "generate a synthetic base (blade, cylinder, sphere, plane) or patch (bump, scratch, "
      "cage, noise) with ground truth");
  auto o = std::make_shared<GenerateOptions>();
  auto out = std::make_shared<std::string>();
  auto truth = std::make_shared<std::string>();
  cmd->add_option("KIND", o->kind, "blade|cylinder|sphere|plane|bump|scratch|cage|noise")
      ->required()
      ->check(CLI::IsMember({"blade", "cylinder", "sphere", "plane", "bump", "scratch", "cage",
                             "noise"}));
  cmd->add_option("-o,--out", *out, "output mesh (.obj .off .ply .stl)")->required();
  cmd->add_option("--truth", *truth,
                  "patches: also write the ground truth (features, per-vertex feature id and "
                  "height) as JSON");
  cmd->add_option("-r,--resolution", o->resolution,
                  "vertices along a side (patch, plane), around a section (blade, cylinder)");
  cmd->add_option("--seed", o->seed, "feature placement / noise seed")->capture_default_str();
  cmd->add_option("--size", o->size, "patch side or diameter, plane side (absolute)");
  cmd->add_option("--shape", o->shape, "patch shape: square|disk")->capture_default_str();
  cmd->add_option("--support", o->support, "patch support: flat|cylinder|sphere")
      ->capture_default_str();
  cmd->add_option("--support-radius", o->support_radius, "radius of a curved support");
  cmd->add_option("--count", o->count, "number of features");
  cmd->add_option("--amplitude", o->amplitude,
                  "bump amplitude, scratch depth, cage height or noise amplitude");
  cmd->add_option("--feature-size", o->feature_size,
                  "bump sigma, scratch width, cage side or noise wavelength");
  cmd->add_option("--naca", o->naca, "blade section, NACA 4-digit code")->capture_default_str();
  cmd->add_option("--chord", o->chord, "blade root chord");
  cmd->add_option("--span", o->span, "blade span");
  cmd->add_option("--twist", o->twist, "blade twist at the tip, degrees");
  cmd->add_option("--taper", o->taper, "blade tip/root chord ratio");
  cmd->add_option("--radius", o->radius, "cylinder or sphere radius");
  cmd->add_option("--height", o->height, "cylinder height");
  cmd->add_flag("--capped", o->capped, "cylinder: close both ends");
  cmd->add_option("--subdivisions", o->subdivisions, "sphere: icosphere subdivisions");
  cmd->callback([&run, o, out, truth] {
    run = [o, out, truth] {
      if (is_patch_kind(o->kind)) {
        auto patch = make_patch(*o);
        write_patch(patch, *out, *truth);
        log("wrote " + *out + ": " + std::to_string(patch.mesh.n_vertices()) + " vertices, " +
            std::to_string(patch.features.size()) + " features");
      } else {
        if (!truth->empty()) throw InvalidInput("--truth applies to patches only");
        const Mesh mesh = make_base(*o);
        io::write_mesh(mesh, *out);
        log("wrote " + *out + ": " + std::to_string(mesh.n_vertices()) + " vertices, " +
            std::to_string(mesh.n_faces()) + " faces");
      }
      return kOk;
    };
  });
}

}  // namespace blend::cli
