#pragma once
// Shared pieces of the blend program: subcommand registration, logging,
// timing, provenance manifests, and the mapping of errors to exit codes.
#include <CLI/CLI.hpp>

#include <chrono>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "libblend/pipeline/gates.h"

namespace blend {
enum class SplitMethod;
}  // namespace blend

namespace blend::cli {

/// Exit codes of the blend program (documented in docs/cli.md).
enum ExitCode : int {
  kOk = 0,
  kFailure = 1,       ///< unexpected internal error
  kUsage = 2,         ///< bad command line (CLI11)
  kInvalidInput = 3,  ///< blend::InvalidInput
  kTopology = 4,      ///< blend::TopologyError
  kIo = 5,            ///< blend::IoError
  kSolver = 6,        ///< blend::SolverError
  kQuality = 7,       ///< --strict: a quality gate failed (libblend/pipeline/gates.h)
};

/// --strict: a quality gate failed; main() exits with kQuality.
class QualityRejected : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// With `strict`, logs every failed gate and throws QualityRejected when
/// one failed (before the caller writes a mesh).
void enforce_gates(const std::vector<GateResult>& gates, bool strict, const std::string& what);

/// Global flags shared by every subcommand.
struct Globals {
  bool quiet = false;
  /// The heap's settings the program runs with (main.cpp), for reports.
  std::string heap;
};
Globals& globals();

/// Progress/info line on stderr unless --quiet.
void log(const std::string& message);

/// Each subcommand registers itself and sets its callback; the callback's
/// return value is the exit code.
using Run = std::function<int()>;
void add_info(CLI::App& app, Run& run);
void add_generate(CLI::App& app, Run& run);
void add_demo(CLI::App& app, Run& run);
void add_segment(CLI::App& app, Run& run);    // experiments/cmd_segment.cpp
void add_thinplate(CLI::App& app, Run& run);  // experiments/cmd_segment.cpp
void add_fit(CLI::App& app, Run& run);        // experiments/cmd_fit.cpp
void add_transfer(CLI::App& app, Run& run);   // experiments/cmd_transfer.cpp
void add_compare(CLI::App& app, Run& run);
void add_quality(CLI::App& app, Run& run);    // experiments/cmd_quality.cpp
void add_render(CLI::App& app, Run& run);     // experiments/cmd_render.cpp
void add_displacement(CLI::App& app, Run& run);  // experiments/cmd_displacement.cpp (export-map, apply-map)
void add_figures(CLI::App& app, Run& run);    // experiments/cmd_figures.cpp
void add_sweep(CLI::App& app, Run& run);     // experiments/cmd_sweep.cpp
void add_place(CLI::App& app, Run& run);     // experiments/cmd_place.cpp
void add_repair(CLI::App& app, Run& run);     // experiments/cmd_repair.cpp
void add_view(CLI::App& app, Run& run);       // experiments/cmd_view.cpp

/// The centre of a disk cut from `source` (read from `path`) by --center:
/// relief (relief_center of libblend/analysis/sweep.h with 32 candidates
/// from `seed`), interior (interior_vertex) or a vertex index; InvalidInput
/// for anything else (experiments/cmd_place.cpp).
int disk_center(const Mesh& source, const std::string& path, const std::string& center,
                double radius, unsigned seed);

/// Accepts any registered linear solver backend name (checked when the
/// command line is parsed, so plug-ins registered in main() count).
CLI::Validator linear_solver_check();

/// The --split flag (paper, height, whole) into `split`; the empty string
/// keeps the library's default. split_method() translates it.
CLI::Option* add_split_option(CLI::App* cmd, std::string& split);
SplitMethod split_method(const std::string& split);

/// Reads an input mesh. With `repair`, repairs it first (blend::repair with
/// its defaults, libblend/repair/repair.h), logs every change as
/// "repair ROLE: ..." and, when `report` is given, stores the repair report
/// under report[ROLE].
Mesh read_input(const std::string& path, const std::string& role, bool repair,
                nlohmann::json* report = nullptr);

/// Wall-clock seconds of named stages, in order.
class StageTimer {
 public:
  /// Runs fn, records its duration under `stage`, logs it.
  void time(const std::string& stage, const std::function<void()>& fn);
  nlohmann::json to_json() const { return stages_; }
  double total() const;

 private:
  nlohmann::json stages_ = nlohmann::json::array();
};

/// Provenance manifest: program version, command line, inputs with content
/// hashes, options, outputs, per-stage timings and diagnostics.
nlohmann::json manifest_header(const std::string& command);
nlohmann::json file_entry(const std::filesystem::path& path);

/// Program version ("0.1.0+<git commit>" when built from a git checkout).
std::string version();

}  // namespace blend::cli
