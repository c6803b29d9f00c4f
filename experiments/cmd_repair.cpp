// blend repair MESH --out FIXED: mesh repair (libblend/repair/repair.h,
// docs/repair.md); the changes on stderr, optionally a JSON report.
#include <string>

#include "experiments/cli.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/repair/json.h"
#include "libblend/repair/repair.h"

namespace blend::cli {

namespace {

struct RepairCliOptions {
  std::string mesh, out, report;
  std::string keep = "significant";
  double needle_threshold = RepairOptions{}.needle_threshold;
  double cap_angle = RepairOptions{}.cap_angle_deg;
  double negligible_size = RepairOptions{}.negligible_size;
  bool no_orient = false, no_merge = false, keep_isolated = false, no_split = false,
       keep_degenerate = false, strict = false;
};

const char* flag_of(const std::string& option) {
  if (option == "needle_threshold") return "--needle-threshold";
  if (option == "cap_angle_deg") return "--cap-angle";
  if (option == "negligible_size") return "--negligible-size";
  if (option == "keep_count") return "--keep";
  return "";
}

RepairOptions repair_options(const RepairCliOptions& c) {
  RepairOptions o;
  o.merge_duplicate_points = !c.no_merge;
  o.remove_isolated_vertices = !c.keep_isolated;
  o.split_non_manifold_vertices = !c.no_split;
  o.remove_degenerate_faces = !c.keep_degenerate;
  o.needle_threshold = c.needle_threshold;
  o.cap_angle_deg = c.cap_angle;
  o.fix_orientation = !c.no_orient;
  o.negligible_size = c.negligible_size;
  if (c.keep == "all") {
    o.keep = KeepComponents::All;
  } else if (c.keep == "significant") {
    o.keep = KeepComponents::Significant;
  } else if (c.keep == "largest") {
    o.keep = KeepComponents::Largest;
  } else {
    std::size_t used = 0;
    int n = 0;
    try {
      n = std::stoi(c.keep, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != c.keep.size() || n < 1)
      throw InvalidInput("--keep: expected all, significant, largest or a count >= 1, got '" +
                         c.keep + "'");
    o.keep = KeepComponents::Largest;
    o.keep_count = n;
  }
  try {
    validate(o);
  } catch (const InvalidOption& e) {
    throw InvalidInput(std::string(flag_of(e.option())) + " (" + e.option() + "): " + e.reason());
  }
  return o;
}

int run_repair(const RepairCliOptions& c) {
  const RepairOptions options = repair_options(c);  // before reading anything
  io::ReadInfo info;
  const Mesh mesh = io::read_mesh(c.mesh, {}, &info);
  log("repair: " + c.mesh + ": " + std::to_string(mesh.n_vertices()) + " vertices, " +
      std::to_string(mesh.n_faces()) + " faces");
  if (info.skipped_faces > 0)
    log("  the reader skipped " + std::to_string(info.skipped_faces) +
        " faces it could not add (first: " + info.first_skip_reason +
        "); they are not in the output");
  const RepairResult r = repair(mesh, options);
  const RepairReport& rep = r.report;
  if (rep.changes.empty()) log("  no repair needed");
  for (const auto& line : rep.changes) log("  " + line);
  log("  result: " + std::to_string(rep.vertices_after) + " vertices, " +
      std::to_string(rep.faces_after) + " faces, " + std::to_string(rep.components_after) +
      (rep.components_after == 1 ? " component, " : " components, ") +
      (rep.valid ? "valid" : "NOT valid"));
  for (const auto& p : rep.problems) log("    - " + p);
  io::write_mesh(r.mesh, c.out);
  if (!c.report.empty()) {
    nlohmann::json j = manifest_header("repair");
    j["inputs"] = {file_entry(c.mesh)};
    j["options"] = options;
    j["reader"] = {{"faces_in_file", info.faces_in_file},
                   {"polygons", info.polygons},
                   {"skipped_faces", info.skipped_faces},
                   {"first_skip_reason", info.first_skip_reason}};
    j["repair"] = rep;
    j["outputs"] = {file_entry(c.out)};
    io::write_json(c.report, j);
  }
  return c.strict && !rep.valid ? kInvalidInput : kOk;
}

}  // namespace

void add_repair(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "repair",
      "repair a mesh (CGAL PMP): merge duplicate points, remove isolated vertices and degenerate "
      "faces, split non-manifold vertices, orient, drop debris components");
  auto o = std::make_shared<RepairCliOptions>();
  cmd->add_option("MESH", o->mesh, "mesh file (.obj .off .ply .stl)")->required();
  cmd->add_option("--out", o->out, "repaired mesh file (written only when the repair succeeded)")
      ->required();
  cmd->add_option("--report", o->report, "write a JSON report (manifest, options, every count)");
  cmd->add_option("--keep", o->keep,
                  "components to keep: all, significant (area above (negligible-size x bbox "
                  "diagonal)^2; default), largest, or N (the N largest by face count)");
  cmd->add_option("--negligible-size", o->negligible_size,
                  "with --keep significant: the fraction of the bounding-box diagonal whose "
                  "square is the smallest area kept (default 0.001)");
  cmd->add_option("--needle-threshold", o->needle_threshold,
                  "a face whose longest edge exceeds this many times its shortest is a needle "
                  "(default 1000)");
  cmd->add_option("--cap-angle", o->cap_angle,
                  "a face with an angle above this many degrees is a cap (default 179; 180: "
                  "caps are left)");
  cmd->add_flag("--no-orient", o->no_orient, "do not turn closed components outward");
  cmd->add_flag("--no-merge", o->no_merge, "do not merge points at identical positions");
  cmd->add_flag("--keep-isolated", o->keep_isolated, "keep the input's isolated vertices");
  cmd->add_flag("--no-split", o->no_split,
                "do not split non-manifold vertices: a mesh with some is refused (exit 4)");
  cmd->add_flag("--keep-degenerate", o->keep_degenerate,
                "do not remove degenerate faces (zero area, needles, caps)");
  cmd->add_flag("--strict", o->strict,
                "exit with code 3 if the repaired mesh is still not valid (it is written)");
  cmd->callback([&run, o] { run = [o] { return run_repair(*o); }; });
}

}  // namespace blend::cli
