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
#include "libblend/core/geometry.h"
#include "libblend/pipeline/json.h"

namespace blend::cli {

namespace {

struct SweepCliOptions {
  std::vector<std::string> bases, sources;
  double cut_radius = 0.1;
  int positions = SweepOptions{}.positions;
  double size = SweepOptions{}.patch_size;
  double lift = SweepOptions{}.lift;
  unsigned seed = SweepOptions{}.seed;
  std::string report, disks_out;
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
  cmd->add_option("--positions", o->positions, "positions per base")->capture_default_str();
  cmd->add_option("--size", o->size, "patch diagonal as a fraction of the base's diagonal")
      ->capture_default_str();
  cmd->add_option("--lift", o->lift, "gap above the base, fraction of the patch diagonal")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "random seed of the positions")->capture_default_str();
  cmd->add_option("--report", o->report, "JSON report: options and every case");
  cmd->add_option("--disks-out", o->disks_out, "directory to write the cut disks to (NAME-disk.obj)");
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
      for (const auto& b : o->bases) bases.push_back({stem(b), io::read_mesh(b)});
      for (const auto& s : o->sources) {
        const Mesh source = io::read_mesh(s);
        const Mesh disk = cut_disk(source, interior_vertex(source),
                                   o->cut_radius * bounding_box_diagonal(source));
        log("sweep: " + stem(s) + ": a disk of " + std::to_string(disk.n_vertices()) +
            " vertices");
        if (!o->disks_out.empty()) {
          std::filesystem::create_directories(o->disks_out);
          io::write_mesh(disk, std::filesystem::path(o->disks_out) / (stem(s) + "-disk.obj"));
        }
        patches.push_back({stem(s), disk});
      }
      const SweepResult r = run_sweep(bases, patches, so);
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
        pb.first += c.ok;
        if (c.ok) {
          stage[0] += c.seconds.segment;
          stage[1] += c.seconds.thin_plate;
          stage[2] += c.seconds.fit;
          stage[3] += c.seconds.reconstruct;
          stage[4] += c.seconds.total;
        }
      }
      for (const auto& [name, n] : per_base)
        std::printf("%-18s %d/%d\n", name.c_str(), n.first, n.second);
      const int ok = r.succeeded();
      std::printf("success: %d/%zu (%.1f%%)\n", ok, r.cases.size(), 100.0 * r.success_rate());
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
        io::write_json(o->report, j);
      }
      return kOk;
    };
  });
}

}  // namespace blend::cli
