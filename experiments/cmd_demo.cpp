// blend demo [--out DIR]: the embedded default. Generates a turbine-blade
// base and a bump patch placed just off its leading edge at mid-span, runs
// the pipeline as far as it exists, and writes what it produced together
// with a JSON manifest (inputs, options, version, per-stage seconds).
#include <cmath>
#include <filesystem>

#include "experiments/cli.h"
#include "experiments/synth_cli.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "libblend/geometry.h"
#include "libblend/validate.h"

namespace blend::cli {

namespace {

struct DemoOptions {
  std::string out = "out/demo";
  int patch_resolution = 65;
  double patch_size = 0.4;       ///< relative to the blade chord
  double gap = 0.02;             ///< patch offset from the base, relative to the chord
  std::uint64_t seed = 1;
};

// Rigid frame that puts the patch (built in z = 0 facing +z) just outside
// the leading edge at mid-span, facing away from the blade.
struct Placement {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  int base_vertex = -1;
};

Placement leading_edge_placement(const Mesh& blade, const synth::BladeOptions& b, double gap) {
  // Section k at mid-span; its leading-edge vertex is local index n_around/2
  // (see synth::blade's vertex layout).
  const int k = (b.n_span - 1) / 2;
  const int le = k * b.n_around + b.n_around / 2;
  const MatX3 N = vertex_normals(blade);
  const auto X = points(blade);
  Placement p;
  p.base_vertex = le;
  const Eigen::Vector3d n = N.row(le).transpose();
  const Eigen::Vector3d span(0, 0, 1);
  const Eigen::Vector3d eu = (span - span.dot(n) * n).normalized();
  const Eigen::Vector3d ev = n.cross(eu);
  p.R.col(0) = eu;
  p.R.col(1) = ev;
  p.R.col(2) = n;
  p.t = X.row(le).transpose() + gap * b.chord * n;
  return p;
}

}  // namespace

void add_demo(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "demo", "generate a blade and a bump patch near its leading edge and run the pipeline");
  auto o = std::make_shared<DemoOptions>();
  cmd->add_option("-o,--out", o->out, "output directory")->capture_default_str();
  cmd->add_option("--patch-resolution", o->patch_resolution, "patch vertices along a side")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "bump placement seed")->capture_default_str();
  cmd->callback([&run, o] {
    run = [o] {
      namespace fs = std::filesystem;
      const fs::path dir = o->out;
      fs::create_directories(dir);
      StageTimer timer;
      nlohmann::json manifest = manifest_header("demo");
      log("blend demo -> " + dir.string());

      GenerateOptions base_opt{.kind = "blade"};
      const auto blade_opt = blade_options(base_opt);
      Mesh blade;
      synth::Patch patch;
      Placement place;
      timer.time("generate", [&] {
        blade = make_base(base_opt);
        GenerateOptions patch_opt{.kind = "bump",
                                  .resolution = o->patch_resolution,
                                  .size = o->patch_size * blade_opt.chord,
                                  .count = 3,
                                  .amplitude = 0.02 * blade_opt.chord,
                                  .feature_size = 0.025 * blade_opt.chord,
                                  .seed = o->seed};
        patch = make_patch(patch_opt);
        place = leading_edge_placement(blade, blade_opt, o->gap);
        auto X = points(patch.mesh);
        X = (X * place.R.transpose()).rowwise() + place.t.transpose();
        patch.support = (patch.support * place.R.transpose()).rowwise() + place.t.transpose();
      });

      ValidationReport base_report, patch_report;
      timer.time("validate", [&] {
        base_report = validate(blade);
        patch_report = validate(patch.mesh);
        require_valid(base_report, "base");
        require_valid(patch_report, "patch");
      });

      const fs::path base_file = dir / "base.ply", patch_file = dir / "patch.ply",
                     truth_file = dir / "patch-truth.json";
      timer.time("write", [&] {
        io::write_mesh(blade, base_file);
        write_patch(patch, patch_file, truth_file);
      });

      manifest["options"] = {{"patch_resolution", o->patch_resolution},
                             {"patch_size_over_chord", o->patch_size},
                             {"gap_over_chord", o->gap},
                             {"seed", o->seed},
                             {"blade",
                              {{"max_camber", blade_opt.max_camber},
                               {"camber_position", blade_opt.camber_position},
                               {"thickness", blade_opt.thickness},
                               {"chord", blade_opt.chord},
                               {"span", blade_opt.span},
                               {"twist_deg", blade_opt.twist_deg},
                               {"taper", blade_opt.taper},
                               {"n_around", blade_opt.n_around},
                               {"n_span", blade_opt.n_span}}}};
      manifest["inputs"] = {{"base", "generated blade"}, {"patch", "generated bump patch"}};
      manifest["placement"] = {
          {"base_vertex", place.base_vertex},
          {"rotation",
           {{place.R(0, 0), place.R(0, 1), place.R(0, 2)},
            {place.R(1, 0), place.R(1, 1), place.R(1, 2)},
            {place.R(2, 0), place.R(2, 1), place.R(2, 2)}}},
          {"translation", {place.t.x(), place.t.y(), place.t.z()}}};
      manifest["diagnostics"] = {
          {"base", {{"vertices", base_report.vertices}, {"faces", base_report.faces},
                    {"genus", base_report.genus}, {"boundary_loops", base_report.boundary_loops}}},
          {"patch", {{"vertices", patch_report.vertices}, {"faces", patch_report.faces},
                     {"boundary_loops", patch_report.boundary_loops},
                     {"features", patch.features.size()}}}};
      manifest["pipeline"] = {{"stages_run", {"generate", "validate", "write"}},
                              {"stages_pending",
                               {"segment", "thinplate", "placement", "region", "parameterize",
                                "align", "map", "reconstruct", "merge"}}};
      manifest["outputs"] = {file_entry(base_file), file_entry(patch_file),
                             file_entry(truth_file)};
      manifest["timings"] = timer.to_json();
      manifest["total_seconds"] = timer.total();
      io::write_json(dir / "manifest.json", manifest);
      log("wrote " + (dir / "manifest.json").string());
      return kOk;
    };
  });
}

}  // namespace blend::cli
