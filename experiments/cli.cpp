#include "experiments/cli.h"

#include "libblend/pipeline/segment.h"

#include <iostream>

#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "io/sha256.h"
#include "libblend/repair/json.h"
#include "libblend/repair/repair.h"
#include "solvers/common/timer.h"
#include "solvers/linear/linear_solver.h"

#ifndef BLEND_VERSION
#define BLEND_VERSION "0.0.0"
#endif

namespace blend::cli {

Globals& globals() {
  static Globals g;
  return g;
}

void log(const std::string& message) {
  if (!globals().quiet) std::cerr << message << "\n";
}

void enforce_gates(const std::vector<GateResult>& gates, bool strict, const std::string& what) {
  if (!strict) return;
  int failed = 0;
  for (const auto& g : gates)
    if (!g.passed) {
      ++failed;
      log("error: " + what + ": quality gate " + g.name + " failed: " + g.message);
    }
  if (failed > 0)
    throw QualityRejected(what + ": " + std::to_string(failed) +
                          " quality gates failed (--strict); no mesh written");
}

Mesh read_input(const std::string& path, const std::string& role, bool repair,
                nlohmann::json* report) {
  Mesh mesh = io::read_mesh(path);
  if (!repair) return mesh;
  RepairResult r = blend::repair(mesh);
  if (r.report.changes.empty()) log("repair " + role + ": nothing to change");
  for (const auto& line : r.report.changes) log("repair " + role + ": " + line);
  if (report) (*report)[role] = r.report;
  return std::move(r.mesh);
}

void StageTimer::time(const std::string& stage, const std::function<void()>& fn) {
  const Timer t0;
  fn();
  const double s = t0.seconds();
  stages_.push_back({{"stage", stage}, {"seconds", s}});
  log("  " + stage + ": " + std::to_string(s) + " s");
}

double StageTimer::total() const {
  double t = 0.0;
  for (const auto& s : stages_) t += s["seconds"].get<double>();
  return t;
}

CLI::Option* add_split_option(CLI::App* cmd, std::string& split) {
  return cmd
      ->add_option("--split", split,
                   "split: whole (default: features grown into their tails until the fill stays "
                   "flat), height (one height refinement), paper (the score alone)")
      ->check(CLI::IsMember({"whole", "height", "paper"}));
}

SplitMethod split_method(const std::string& split) {
  if (split == "paper") return SplitMethod::paper;
  if (split == "height") return SplitMethod::height;
  if (split == "whole") return SplitMethod::whole;
  throw InvalidInput("unknown split '" + split + "' (known: whole, height, paper)");
}

CLI::Validator linear_solver_check() {
  return CLI::Validator(
      [](std::string& name) -> std::string {
        if (solvers::has_linear_solver(name)) return {};
        std::string known;
        for (const auto& n : solvers::linear_solver_names()) known += (known.empty() ? "" : ", ") + n;
        return "unknown linear solver '" + name + "' (known: " + known + ")";
      },
      "SOLVER");
}

std::string version() { return BLEND_VERSION; }

nlohmann::json manifest_header(const std::string& command) {
  nlohmann::json j{{"program", "blend"}, {"version", version()}, {"command", command}};
  if (!globals().heap.empty()) j["heap"] = globals().heap;
  return j;
}

nlohmann::json file_entry(const std::filesystem::path& path) {
  nlohmann::json j{{"path", path.string()}};
  if (std::filesystem::is_regular_file(path)) {
    j["bytes"] = std::filesystem::file_size(path);
    j["sha256"] = io::file_sha256(path);
  }
  return j;
}

}  // namespace blend::cli
