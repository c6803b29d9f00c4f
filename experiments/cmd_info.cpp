// blend info MESH...: validation report of mesh files.
#include <iostream>

#include "experiments/cli.h"
#include "io/mesh_io.h"
#include "libblend/core/geometry.h"
#include "libblend/analysis/json.h"
#include "libblend/core/validate.h"

namespace blend::cli {


void add_info(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand("info", "validate mesh files and print their topology");
  struct Options {
    std::vector<std::string> files;
    bool json = false;
    bool strict = false;
  };
  auto opt = std::make_shared<Options>();
  cmd->add_option("MESH", opt->files, "mesh files (.obj .off .ply .stl)")->required();
  cmd->add_flag("--json", opt->json, "print one JSON document instead of text");
  cmd->add_flag("--strict", opt->strict,
                "exit with code 3 (invalid input) if any mesh has a problem");
  cmd->callback([&run, opt] {
    run = [opt] {
      const auto& [files, json, strict] = *opt;
      nlohmann::json all = nlohmann::json::array();
      bool all_ok = true;
      for (const auto& f : files) {
        io::ReadInfo info;
        const Mesh mesh = io::read_mesh(f, {}, &info);
        const auto r = validate(mesh);
        auto problems = r.problems();
        // What the reader had to change is part of the report.
        if (info.polygons > 0)
          problems.insert(problems.begin(), std::to_string(info.polygons) +
                                                " non-triangle faces in the file (triangulated)");
        if (info.skipped_faces > 0)
          problems.insert(problems.begin(),
                          std::to_string(info.skipped_faces) +
                              " faces could not be added and were skipped (non-manifold or "
                              "invalid; first: " + info.first_skip_reason + ")");
        all_ok = all_ok && problems.empty();
        nlohmann::json j = r;
        j["file"] = f;
        j["format"] = io::format_name(info.format);
        j["problems"] = problems;
        j["valid"] = problems.empty();
        j["faces_in_file"] = info.faces_in_file;
        j["bounding_box_diagonal"] = bounding_box_diagonal(mesh);
        j["mean_edge_length"] = mean_edge_length(mesh);
        j["surface_area"] = surface_area(mesh);
        if (r.boundary_loops == 0 && r.manifold()) j["signed_volume"] = signed_volume(mesh);
        if (json) {
          all.push_back(j);
          continue;
        }
        std::cout << f << " (" << io::format_name(info.format) << ")\n"
                  << "  vertices: " << r.vertices << "\n  faces: " << r.faces
                  << "\n  edges: " << r.edges << "\n  boundary loops: " << r.boundary_loops
                  << "\n  connected components: " << r.components
                  << "\n  Euler characteristic: " << r.euler_characteristic << "\n  genus: "
                  << (r.genus >= 0 ? std::to_string(r.genus) : "undefined (not manifold)")
                  << "\n  bounding box diagonal: " << j["bounding_box_diagonal"].get<double>()
                  << "\n  mean edge length: " << j["mean_edge_length"].get<double>()
                  << "\n  surface area: " << j["surface_area"].get<double>() << "\n";
        if (j.contains("signed_volume"))
          std::cout << "  signed volume: " << j["signed_volume"].get<double>() << "\n";
        if (problems.empty()) {
          std::cout << "  status: valid\n";
        } else {
          std::cout << "  problems:\n";
          for (const auto& p : problems) std::cout << "    - " << p << "\n";
        }
      }
      if (json) std::cout << (all.size() == 1 ? all[0] : all).dump(2) << "\n";
      return strict && !all_ok ? kInvalidInput : kOk;
    };
  });
}

}  // namespace blend::cli
