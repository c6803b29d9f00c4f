// blend view MESH... --html FILE: any meshes in one interactive HTML page
// (report/pages.h).
#include "experiments/cli.h"
#include "io/mesh_io.h"
#include "report/pages.h"

namespace blend::cli {

void add_view(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "view", "write one self-contained interactive HTML page of meshes (orbit, zoom, a check "
              "box per mesh; docs/report.md)");
  auto meshes = std::make_shared<std::vector<std::string>>();
  auto html = std::make_shared<std::string>();
  cmd->add_option("MESH", *meshes, "mesh files (.obj .off .ply .stl)")->required();
  cmd->add_option("--html", *html, "output page (.html)")->required();
  cmd->callback([&run, meshes, html] {
    run = [meshes, html] {
      std::vector<Mesh> read;
      read.reserve(meshes->size());
      for (const auto& f : *meshes) {
        io::ReadInfo info;
        read.push_back(io::read_mesh(f, {}, &info));
        if (info.skipped_faces > 0)
          log("warning: " + f + ": " + std::to_string(info.skipped_faces) +
              " faces could not be added and are not shown (first: " + info.first_skip_reason + ")");
      }
      std::vector<const Mesh*> ptrs;
      for (const auto& m : read) ptrs.push_back(&m);
      const auto written =
          report::write_html(report::view_page(ptrs, *meshes, "blend view"), *html);
      log("wrote " + *html + " (" + std::to_string(written.bytes / 1024) + " KiB" +
          (written.decimated_layers > 0
               ? ", " + std::to_string(written.decimated_layers) +
                     (written.decimated_layers == 1 ? " mesh" : " meshes") + " decimated for the preview"
               : std::string()) +
          ")");
      return kOk;
    };
  });
}

}  // namespace blend::cli
