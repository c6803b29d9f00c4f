// blend render MESH... --out IMG.png: headless PNG image of one or more
// meshes (render/render.h, docs/rendering.md).
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "experiments/cli.h"
#include "io/mesh_io.h"
#include "render/render.h"
#include "libblend/core/errors.h"

namespace blend::cli {

namespace {

struct RenderCliOptions {
  std::vector<std::string> meshes;
  std::string out;
  int width = 800, height = 600, supersample = 2;
  std::vector<double> view = {30, 25};
  std::vector<double> range;
  bool perspective = false;
  bool wireframe = false;
  bool colorbar = false;
  double margin = 0.05;
  std::string scalar;
  std::string colormap = "viridis";
};

/// Whitespace-separated numbers ("nan" allowed), '#' starts a comment.
std::vector<double> read_scalar_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open scalar file " + path + ": " + std::strerror(errno));
  std::vector<double> values;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream tokens(line);
    std::string tok;
    while (tokens >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0' || std::isinf(v))
        throw InvalidInput("scalar file " + path + ", line " + std::to_string(line_no) + ": '" +
                           tok + "' is not a finite number (one value per vertex, or nan)");
      values.push_back(v);
    }
  }
  if (in.bad()) throw IoError("cannot read scalar file " + path);
  return values;
}

}  // namespace

void add_render(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "render", "write a PNG image of one or more meshes (software renderer, no display needed)");
  auto o = std::make_shared<RenderCliOptions>();
  cmd->add_option("MESH", o->meshes, "mesh files (.obj .off .ply .stl), drawn in one scene")
      ->required();
  cmd->add_option("--out", o->out, "output image (.png)")->required();
  cmd->add_option("--width", o->width, "image width in pixels [16, 16384]")->capture_default_str();
  cmd->add_option("--height", o->height, "image height in pixels [16, 16384]")
      ->capture_default_str();
  cmd->add_option("--supersample", o->supersample, "anti-aliasing factor per axis [1, 8]")
      ->capture_default_str();
  cmd->add_option("--view", o->view,
                  "camera direction AZ,EL in degrees (z up; 0,0 looks from +x; -90,90 is a plan "
                  "view from +z)")
      ->delimiter(',')
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--margin", o->margin, "free border as a fraction of the image size [0, 0.45]")
      ->capture_default_str();
  cmd->add_flag("--perspective", o->perspective, "perspective camera (30° field of view)");
  cmd->add_flag("--wireframe", o->wireframe, "draw the triangle edges");
  cmd->add_option("--scalar", o->scalar,
                  "text file with one value per vertex of the first mesh, shown with --colormap");
  cmd->add_option("--colormap", o->colormap, "viridis, magma, coolwarm or gray")
      ->check(CLI::IsMember({"viridis", "magma", "coolwarm", "gray"}))
      ->capture_default_str();
  cmd->add_option("--range", o->range, "scalar range MIN,MAX (default: from the data)")
      ->delimiter(',')
      ->expected(2);
  cmd->add_flag("--colorbar", o->colorbar, "draw the colour map at the right edge (with --scalar)");
  cmd->callback([&run, o] {
    run = [o] {
      std::filesystem::path out(o->out);
      std::string ext = out.extension().string();
      for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (ext != ".png")
        throw InvalidInput("--out " + o->out + ": the image must be a .png file");
      std::vector<Mesh> meshes;
      meshes.reserve(o->meshes.size());
      std::vector<io::ReadInfo> infos(o->meshes.size());
      for (std::size_t k = 0; k < o->meshes.size(); ++k) {
        meshes.push_back(io::read_mesh(o->meshes[k], {}, &infos[k]));
        if (infos[k].skipped_faces > 0)
          log("warning: " + o->meshes[k] + ": " + std::to_string(infos[k].skipped_faces) +
              " faces could not be added and are not drawn (first: " +
              infos[k].first_skip_reason + ")");
      }
      std::vector<io::RenderItem> items(meshes.size());
      for (std::size_t k = 0; k < meshes.size(); ++k) {
        auto& it = items[k];
        it.mesh = &meshes[k];
        it.wireframe = o->wireframe;
        if (k > 0) it.color = io::label_colors({static_cast<int>(k) - 1})[0];
        if (infos[k].has_colors && meshes[k].has_vertex_colors()) {
          it.vertex_colors.reserve(meshes[k].n_vertices());
          for (const auto& v : meshes[k].vertices()) {
            const auto& c = meshes[k].color(v);
            it.vertex_colors.push_back({c[0], c[1], c[2]});
          }
        }
      }
      if (!o->scalar.empty()) {
        items[0].scalar = read_scalar_file(o->scalar);
        if (items[0].scalar.size() != meshes[0].n_vertices())
          throw InvalidInput("--scalar " + o->scalar + " has " +
                             std::to_string(items[0].scalar.size()) + " values but " +
                             o->meshes[0] + " has " + std::to_string(meshes[0].n_vertices()) +
                             " vertices (one value per vertex of the first mesh)");
      }
      io::RenderOptions ro;
      ro.width = o->width;
      ro.height = o->height;
      ro.supersample = o->supersample;
      ro.view.azimuth_deg = o->view.at(0);
      ro.view.elevation_deg = o->view.at(1);
      ro.view.perspective = o->perspective;
      ro.view.margin = o->margin;
      ro.colormap = o->colormap;
      ro.colorbar = o->colorbar;
      if (!o->range.empty()) {
        ro.scalar_min = o->range.at(0);
        ro.scalar_max = o->range.at(1);
      }
      StageTimer timer;
      io::Image img;
      timer.time("render", [&] { img = io::render(items, ro); });
      io::write_png(img, o->out);
      log("wrote " + o->out + " (" + std::to_string(img.width) + "x" +
          std::to_string(img.height) + ")");
      return kOk;
    };
  });
}

}  // namespace blend::cli
