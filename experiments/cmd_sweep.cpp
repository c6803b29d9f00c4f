// blend sweep --base B... --source S...: a placement sweep (libblend/analysis/
// sweep.h, docs/sweep.md). Cuts a disk out of every detail source, places it
// over every base at random positions and transfers it; prints one line per
// case, the success rate and the mean per-stage times.
#include <cstdio>
#include <filesystem>
#include <map>

#include "experiments/cli.h"
#include "experiments/transfer_flags.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "libblend/analysis/sweep.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/json.h"

namespace blend::cli {

namespace {

struct SweepCliOptions {
  std::vector<std::string> bases, sources;
  double cut_radius = 0.08;
  std::string center = "relief";
  int positions = SweepOptions{}.positions;
  double size = SweepOptions{}.patch_size;
  double lift = SweepOptions{}.lift;
  unsigned seed = SweepOptions{}.seed;
  std::string report, disks_out, out_dir;
  TransferFlags flags;
};

std::string stem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

}  // namespace

void add_sweep(CLI::App& app, Run& run) {
  auto* cmd = app.add_subcommand(
      "sweep", "placement sweep: disks cut from detail sources, transferred onto bases at random "
               "positions; prints the success rate and per-stage times");
  auto o = std::make_shared<SweepCliOptions>();
  cmd->add_option("--base", o->bases, "base mesh (repeatable)")->required();
  cmd->add_option("--source", o->sources,
                  "detail source to cut a disk from, around its most interior vertex (repeatable)")
      ->required();
  cmd->add_option("--cut-radius", o->cut_radius,
                  "geodesic radius of the cut disk, fraction of the source's diagonal")
      ->capture_default_str();
  cmd->add_option("--center", o->center,
                  "centre of the cut disk: relief (the largest height-field disk of 32 "
                  "candidates), interior (farthest from the boundary), a vertex index, or whole "
                  "(the source is the patch)")
      ->capture_default_str();
  cmd->add_option("--positions", o->positions, "positions per base")->capture_default_str();
  cmd->add_option("--size", o->size, "patch diagonal as a fraction of the base's diagonal")
      ->capture_default_str();
  cmd->add_option("--lift", o->lift, "gap above the base, fraction of the patch diagonal")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "random seed of the positions")->capture_default_str();
  cmd->add_option("--report", o->report, "JSON report: options and every case");
  cmd->add_option("--disks-out", o->disks_out, "directory to write the cut disks to (NAME-disk.obj)");
  cmd->add_option("--out-dir", o->out_dir,
                  "directory for every case's placed patch and blended result "
                  "(BASE-PATCH-POSITION-placed.obj, -blended.obj)");
  o->flags.add_to(cmd);
  cmd->callback([&run, o] {
    run = [o] {
      SweepOptions so;
      so.transfer = o->flags.options();
      so.positions = o->positions;
      so.patch_size = o->size;
      so.lift = o->lift;
      so.seed = o->seed;
      if (!(o->cut_radius > 0)) throw InvalidInput("--cut-radius must be positive");
      std::vector<NamedMesh> bases, patches;
      for (const auto& b : o->bases)
        bases.push_back({stem(b), read_input(b, stem(b), o->flags.repair())});
      for (const auto& s : o->sources) {
        const Mesh source = read_input(s, stem(s), o->flags.repair());
        const double radius = o->cut_radius * bounding_box_diagonal(source);
        // whole: the source is the patch already (a disk cut elsewhere).
        const int center =
            o->center == "whole" ? 0 : disk_center(source, s, o->center, radius, o->seed);
        const Mesh disk = o->center == "whole" ? source : cut_disk(source, center, radius);
        log("sweep: " + stem(s) + ": a disk of " + std::to_string(disk.n_vertices()) +
            " vertices around vertex " + std::to_string(center));
        if (!o->disks_out.empty()) {
          std::filesystem::create_directories(o->disks_out);
          io::write_mesh(disk, std::filesystem::path(o->disks_out) / (stem(s) + "-disk.obj"));
        }
        patches.push_back({stem(s), disk});
      }
      SweepObserver write;
      if (!o->out_dir.empty()) {
        std::filesystem::create_directories(o->out_dir);
        write = [o](const SweepCase& c, const Mesh& placed, const TransferResult* t) {
          const auto name = c.base + "-" + c.patch + "-" + std::to_string(c.position);
          const std::filesystem::path dir(o->out_dir);
          io::write_mesh(placed, dir / (name + "-placed.obj"));
          if (t) io::write_mesh(t->blended, dir / (name + "-blended.obj"));
        };
      }
      const SweepResult r = run_sweep(bases, patches, so, write);
      std::map<std::string, std::pair<int, int>> per_base;
      double stage[6] = {0, 0, 0, 0, 0, 0};
      for (const auto& c : r.cases) {
        std::string gates;
        for (const auto& g : c.failed_gates) gates += (gates.empty() ? " (gates failed: " : ", ") + g;
        if (!gates.empty()) gates += ")";
        std::printf("%-18s %-12s %3d  %s\n", c.base.c_str(), c.patch.c_str(), c.position,
                    c.ok ? ("ok" + gates).c_str() : (c.error_type + ": " + c.message).c_str());
        auto& pb = per_base[c.base];
        pb.second += 1;
        pb.first += o->flags.strict() ? c.clean() : c.ok;
        if (o->flags.strict() ? c.clean() : c.ok) {
          stage[0] += c.seconds.segment;
          stage[1] += c.seconds.thin_plate;
          stage[2] += c.seconds.fit;
          stage[3] += c.seconds.reconstruct;
          stage[4] += c.seconds.total;
        }
      }
      for (const auto& [name, n] : per_base)
        std::printf("%-18s %d/%d\n", name.c_str(), n.first, n.second);
      // --strict: a case whose quality gates failed counts as failed.
      const int ok = o->flags.strict() ? r.clean() : r.succeeded();
      std::printf("success: %d/%zu (%.1f%%); every quality gate passed: %d/%zu\n", ok,
                  r.cases.size(), r.cases.empty() ? 0.0 : 100.0 * ok / r.cases.size(), r.clean(),
                  r.cases.size());
      if (ok > 0)
        std::printf("mean seconds: segment %.3f, thin-plate %.3f, fit %.3f, reconstruct %.3f, "
                    "total %.3f\n",
                    stage[0] / ok, stage[1] / ok, stage[2] / ok, stage[3] / ok, stage[4] / ok);
      if (!o->report.empty()) {
        auto j = manifest_header("sweep");
        j["options"] = finite_json(so.transfer);
        j["sweep"] = {{"positions", so.positions}, {"size", so.patch_size}, {"lift", so.lift},
                      {"seed", so.seed}, {"cut_radius", o->cut_radius}};
        nlohmann::json cases = nlohmann::json::array();
        for (const auto& c : r.cases)
          cases.push_back({{"base", c.base}, {"patch", c.patch}, {"position", c.position},
                           {"base_vertex", c.base_vertex}, {"ok", c.ok},
                           {"error_type", c.error_type}, {"message", c.message},
                           {"warnings", c.warnings}, {"failed_gates", c.failed_gates},
                           {"seconds", c.seconds}});
        j["cases"] = cases;
        j["success_rate"] = r.success_rate();
        j["clean"] = r.clean();
        io::write_json(o->report, j);
      }
      return kOk;
    };
  });
}

}  // namespace blend::cli
