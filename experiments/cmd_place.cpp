// blend place --out FILE (--source MESH | --patch MESH) [--base MESH]: the
// inputs of one study case (docs/studies.md). Cuts a disk out of a detail
// source (around a vertex: k rings or a geodesic radius), and/or places a
// patch over a base at a given vertex or at one of a seeded random set of
// vertices, with the functions of the placement sweep
// (libblend/analysis/sweep.h, docs/sweep.md). --info writes what was chosen.
#include <cmath>
#include <random>

#include "experiments/cli.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "libblend/analysis/sweep.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/region.h"

namespace blend::cli {

namespace {

struct PlaceCliOptions {
  std::string source, patch, base, out, info;
  std::string center = "relief";
  int rings = 0;
  double cut_radius = 0.0;
  int vertex = -1;
  int positions = 0;
  int index = 0;
  double size = SweepOptions{}.patch_size;
  double lift = SweepOptions{}.lift;
  unsigned seed = SweepOptions{}.seed;
  bool repair = false;
};

// The disk around the centre: its k-ring (--rings) or its geodesic ball
// (--cut-radius, a fraction of the source's diagonal).
Mesh cut(const PlaceCliOptions& o, const Mesh& source, nlohmann::json& info) {
  if ((o.rings > 0) == (o.cut_radius > 0))
    throw InvalidInput("--source needs exactly one of --rings N (> 0) or --cut-radius F (> 0)");
  const double diagonal = bounding_box_diagonal(source);
  // relief needs a radius to judge candidate disks; with --rings it uses
  // the mean edge length times the ring count.
  const double radius =
      o.cut_radius > 0 ? o.cut_radius * diagonal : o.rings * mean_edge_length(source);
  const int center = disk_center(source, o.source, o.center, radius, o.seed);
  RegionOptions ro;
  if (o.rings > 0) {
    ro.method = RegionMethod::Rings;
    ro.rings = o.rings;
  } else {
    ro.method = RegionMethod::Geodesic;
    ro.radius = radius;
  }
  Mesh disk = extract_region(source, {center}, ro).mesh;
  info["cut"] = {{"center", center}, {"rings", o.rings}, {"cut_radius", o.cut_radius},
                 {"vertices", disk.n_vertices()}};
  return disk;
}

// The base vertex (--vertex, or the --index-th of --positions drawn by area
// from --seed) and the spin about its normal (the index-th draw of a
// generator seeded from --seed; 0 for --vertex).
std::pair<int, double> anchor(const PlaceCliOptions& o, const Mesh& base) {
  const int n = static_cast<int>(base.n_vertices());
  if (o.vertex >= 0) {
    if (o.vertex >= n) throw InvalidInput("--vertex " + std::to_string(o.vertex) +
                                          " is not a vertex of " + o.base);
    return {o.vertex, 0.0};
  }
  if (o.positions <= 0) throw InvalidInput("--base needs --vertex V or --positions N (> 0)");
  if (o.index < 0 || o.index >= o.positions)
    throw InvalidInput("--index must be in [0, --positions), got " + std::to_string(o.index));
  const std::vector<int> where = sample_vertices(base, o.positions, o.seed);
  std::mt19937 spin_gen(o.seed * 31u);
  double spin = 0.0;
  for (int k = 0; k <= o.index; ++k) spin = 2.0 * M_PI * (static_cast<double>(spin_gen()) / 4294967296.0);
  return {where[static_cast<size_t>(o.index)], spin};
}

}  // namespace

int disk_center(const Mesh& source, const std::string& path, const std::string& center,
                double radius, unsigned seed) {
  if (center == "relief") return relief_center(source, radius, 32, seed);
  if (center == "interior") return interior_vertex(source);
  int v = -1;
  try {
    size_t used = 0;
    v = std::stoi(center, &used);
    if (used != center.size()) throw std::invalid_argument(center);
  } catch (const std::logic_error&) {
    throw InvalidInput("--center expects relief, interior or a vertex index, got '" + center +
                       "'");
  }
  if (v < 0 || v >= static_cast<int>(source.n_vertices()))
    throw InvalidInput("--center " + center + " is not a vertex of " + path);
  return v;
}

void add_place(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "place", "a study case's patch: cut a disk out of a detail source and/or place a patch "
               "over a base at a given or a seeded random vertex");
  auto o = std::make_shared<PlaceCliOptions>();
  cmd->add_option("--source", o->source, "detail source to cut a disk from");
  cmd->add_option("--patch", o->patch, "patch to place as it is (instead of --source)");
  cmd->add_option("--center", o->center,
                  "--source: centre of the disk: relief, interior or a vertex index")
      ->capture_default_str();
  cmd->add_option("--rings", o->rings, "--source: the disk is the centre's N-ring");
  cmd->add_option("--cut-radius", o->cut_radius,
                  "--source: the disk is the geodesic ball of F x the source's diagonal");
  cmd->add_option("--base", o->base, "base to place the patch over (none: write the patch)");
  cmd->add_option("--vertex", o->vertex, "--base: place over this base vertex");
  cmd->add_option("--positions", o->positions,
                  "--base: draw N base vertices by area from --seed ...");
  cmd->add_option("--index", o->index, "... and place over the INDEX-th of them")
      ->capture_default_str();
  cmd->add_option("--size", o->size, "patch diagonal as a fraction of the base's diagonal")
      ->capture_default_str();
  cmd->add_option("--lift", o->lift, "gap above the base, fraction of the patch diagonal")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "seed of the relief centre and of the positions")
      ->capture_default_str();
  cmd->add_flag("--repair", o->repair, "repair the input meshes first (docs/repair.md)");
  cmd->add_option("-o,--out", o->out, "the patch (mesh file)")->required();
  cmd->add_option("--info", o->info, "JSON: the disk's centre, the base vertex, the spin");
  cmd->callback([&run, o] {
    run = [o] {
      if (o->source.empty() == o->patch.empty())
        throw InvalidInput("place: give exactly one of --source (cut a disk) or --patch");
      if (!(o->size > 0) || !std::isfinite(o->size)) throw InvalidInput("--size must be positive");
      nlohmann::json info = manifest_header("place");
      Mesh patch;
      if (!o->source.empty()) {
        info["inputs"]["source"] = file_entry(o->source);
        patch = cut(*o, read_input(o->source, "source", o->repair), info);
      } else {
        info["inputs"]["patch"] = file_entry(o->patch);
        patch = read_input(o->patch, "patch", o->repair);
      }
      if (!o->base.empty()) {
        info["inputs"]["base"] = file_entry(o->base);
        const Mesh base = read_input(o->base, "base", o->repair);
        const auto [v, spin] = anchor(*o, base);
        const MatX3 N = vertex_normals(base);
        patch = place_patch(patch, points(base).row(v).transpose(), N.row(v).transpose(),
                            o->size * bounding_box_diagonal(base), o->lift, spin);
        info["placement"] = {{"base_vertex", v}, {"spin", spin}, {"size", o->size},
                             {"lift", o->lift}, {"seed", o->seed}, {"positions", o->positions},
                             {"index", o->index}};
      }
      io::write_mesh(patch, o->out);
      info["outputs"] = {file_entry(o->out)};
      if (!o->info.empty()) io::write_json(o->info, info);
      log("wrote " + o->out + ": " + std::to_string(patch.n_vertices()) + " vertices");
      return kOk;
    };
  });
}

}  // namespace blend::cli
