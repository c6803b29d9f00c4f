// blend quality MESH [--against PATCH] [--json]: the mesh-quality report
// (libblend/analysis/quality.h) and, with --against, the distance between PATCH and
// the part of MESH over it.
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>

#include "experiments/cli.h"
#include "libblend/analysis/json.h"
#include "libblend/analysis/quality.h"
#include "io/mesh_io.h"
#include "libblend/core/geometry.h"

namespace blend {

namespace cli {

namespace {

std::string fmt(const char* format, double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, value);
  return buf;
}

}  // namespace

void add_quality(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "quality", "mesh-quality report: angles, aspect ratios, topology, self-intersections");
  struct Options {
    std::string mesh, against;
    bool json = false;
    bool no_self_intersections = false;
  };
  auto opt = std::make_shared<Options>();
  cmd->add_option("MESH", opt->mesh, "mesh file (.obj .off .ply .stl)")->required();
  cmd->add_option("--against", opt->against,
                  "blended patch: also report the distance between it and the part of MESH over it");
  cmd->add_flag("--json", opt->json, "print one JSON document instead of the table");
  cmd->add_flag("--no-self-intersections", opt->no_self_intersections,
                "skip the self-intersection test");
  cmd->callback([&run, opt] {
    run = [opt] {
      io::ReadInfo info;
      const Mesh mesh = io::read_mesh(opt->mesh, {}, &info);
      std::vector<std::string> warnings;
      if (info.skipped_faces > 0)
        warnings.push_back(std::to_string(info.skipped_faces) +
                           " faces of the file could not be added and were skipped (" +
                           info.first_skip_reason + "); they are not in the report");
      const QualityReport q =
          mesh_quality(mesh, {.self_intersections = !opt->no_self_intersections});
      nlohmann::json j = q;
      j["file"] = opt->mesh;
      j["bounding_box_diagonal"] = bounding_box_diagonal(mesh);
      std::optional<SurfaceDistance> d;
      double patch_diag = 0.0;
      if (!opt->against.empty()) {
        const Mesh patch = io::read_mesh(opt->against);
        d = region_distance(mesh, patch);
        patch_diag = bounding_box_diagonal(patch);
        j["against"] = *d;
        j["against"]["file"] = opt->against;
        j["against"]["patch_bounding_box_diagonal"] = patch_diag;
      }
      j["warnings"] = warnings;
      if (opt->json) {
        std::cout << j.dump(2) << "\n";
        return kOk;
      }
      auto count = [](int n) { return n >= 0 ? std::to_string(n) : std::string("n/a"); };
      std::ostringstream s;
      s << opt->mesh << "\n"
        << "  vertices                 " << q.vertices << "\n"
        << "  faces                    " << q.faces << "\n"
        << "  min angle                " << fmt("%.3f deg", q.min_angle_deg) << "\n"
        << "  mean angle               " << fmt("%.3f deg", q.mean_angle_deg) << "\n"
        << "  triangles < 10 deg       " << fmt("%.3f %%", 100 * q.share_below_10deg) << "\n"
        << "  triangles > 150 deg      " << fmt("%.3f %%", 100 * q.share_above_150deg) << "\n"
        << "  aspect ratio p50/p90/p99 " << fmt("%.3f", q.aspect_p50) << " / "
        << fmt("%.3f", q.aspect_p90) << " / " << fmt("%.3f", q.aspect_p99) << "\n"
        << "  aspect ratio max         " << fmt("%.3f", q.aspect_max) << "\n"
        << "  degenerate faces         " << q.degenerate_faces << "\n"
        << "  flipped faces            " << q.flipped_faces << "\n"
        << "  non-manifold edges       " << q.non_manifold_edges << "\n"
        << "  non-manifold vertices    " << q.non_manifold_vertices << "\n"
        << "  isolated vertices        " << q.isolated_vertices << "\n"
        << "  boundary loops           " << q.boundary_loops << "\n"
        << "  components               " << q.components << "\n"
        << "  genus                    " << (q.genus >= 0 ? std::to_string(q.genus) : "undefined (not manifold)") << "\n"
        << "  self-intersections       " << count(q.self_intersections) << " face pairs\n";
      if (d) {
        s << "  against " << opt->against << "\n"
          << "    Hausdorff              " << fmt("%.6g", d->hausdorff)
          << fmt(" (%.3g of the patch diagonal)", d->hausdorff / patch_diag) << "\n"
          << "    RMS                    " << fmt("%.6g", d->rms) << "\n"
          << "    mean                   " << fmt("%.6g", d->mean) << "\n"
          << "    samples                " << d->samples << "\n";
      }
      for (const auto& w : warnings) s << "  warning: " << w << "\n";
      std::cout << s.str();
      return kOk;
    };
  });
}

}  // namespace cli
}  // namespace blend
