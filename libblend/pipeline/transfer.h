#pragma once
// The whole detail transfer (paper §3, figure 6; DESIGN.md §1 stages 1–8),
// as one call or in two steps:
//
//   segment (P → I_feature, I_smooth)                     libblend/pipeline/segment.h
//   → thin-plate (P, I_smooth → 𝒫)                       libblend/pipeline/thinplate.h
//   → fit (placement → region → parameterize → align → map: 𝒫 → 𝒫′)
//                                                          libblend/pipeline/fit.h
//   → reconstruct (P, 𝒫′, I_smooth → P′)                  libblend/pipeline/reconstruct.h
//
//   transfer(patch, base)                       stages 1–8 in one call
//   prepare_transfer(patch, base) → prepared    stages 1–7, once
//   reconstruct(prepared, "arap"), reconstruct(prepared, "biharmonic"), …
//                                               stage 8 per method, reusing the
//                                               segmentation and the fit
//
// transfer() is exactly reconstruct(prepare_transfer(…), options.reconstruct):
// the same options give bit-identical meshes either way.
//
// Options are checked as a whole before any stage runs (validate(); an
// InvalidOption names the option by its JSON path, libblend/pipeline/json.h).
// One solver choice: TransferOptions::solver, when set, is the linear solver
// backend of every stage; when empty every stage keeps its own default
// (resolve() gives the options each stage actually runs with). The blend
// program uses the same defaults, so C++ and the command line agree.
//
// Merging P′ into the base (stage 9) is not done here: P′ is returned as a
// separate mesh lying on the base (DESIGN.md's default "keep separate");
// merge() (libblend/merge/merge.h) makes one mesh of the base and this result.
//
// Errors: every exception carries the name of the stage that raised it at
// the front of its message — "patch: ", "segment: ", "thinplate: ",
// "base: ", "placement: ", "region: ", "parameterize (patch): ",
// "parameterize (base region): ", "align: ", "map: ", "reconstruct: " —
// and keeps its type (InvalidInput, TopologyError, SolverError).
#include <functional>
#include <string>
#include <vector>

#include "libblend/pipeline/fit.h"
#include "libblend/pipeline/gates.h"
#include "libblend/core/mesh.h"
#include "libblend/pipeline/reconstruct.h"
#include "libblend/pipeline/segment.h"
#include "libblend/pipeline/thinplate.h"

namespace blend {

struct TransferOptions {
  SegmentOptions segment{};
  ThinPlateOptions thin_plate{};
  FitOptions fit{};
  ReconstructOptions reconstruct{};
  /// Thresholds of the quality gates (libblend/pipeline/gates.h), checked
  /// after stages 1–7; a failed gate is a warning.
  QualityGateOptions quality{};
  /// When non-empty, the linear solver backend of every stage (segment,
  /// thin-plate, parameterization, reconstruction), overriding theirs; any
  /// registered name (solvers::linear_solver_names()). Empty: each stage's
  /// own default.
  std::string solver;
  /// Threads for the stages that use them (0: hardware, capped at 8).
  int num_threads = 0;
  /// Called with a line at the start and end of every stage (e.g. to log
  /// progress on stderr); may be empty.
  std::function<void(const std::string&)> progress;
};

struct TransferTimings {
  double validate = 0, segment = 0, thin_plate = 0, fit = 0, reconstruct = 0, total = 0;
  /// Stages 1–7 (validate, segment, thin-plate, fit): what prepare_transfer
  /// took, shared by every reconstruct() of the same preparation.
  double prepare = 0;
  /// The method's prepare() (its factorizations, which need only P, 𝒫 and
  /// I_smooth). transfer() runs it on a thread of its own beside the fit,
  /// so it overlaps `fit` (and `reconstruct` waits for what is left of it);
  /// reconstruct() of a preparation runs it first, as part of `reconstruct`.
  double reconstruct_prepare = 0;
  FitTimings fit_stages;  ///< placement, region, parameterize, align, map
};

struct TransferResult {
  Mesh blended;                 ///< P′ (the patch's connectivity, on the base)
  SegmentResult segmentation;
  ThinPlateResult thin_plate;   ///< 𝒫
  FitResult fit;                ///< 𝒫′ = fit.fitted
  ReconstructResult reconstruction;
  TransferTimings seconds;
  std::vector<std::string> warnings;  ///< of every stage, prefixed with its name
  std::vector<GateResult> gates;      ///< every quality gate, passed or not
  /// True when some gate failed (its message is also among the warnings).
  bool gates_failed() const;
};

/// Checks every option (ranges, registered solver and method names, choices
/// that contradict each other) without touching a mesh. Throws
/// InvalidOption (an InvalidInput) naming the first bad one by its path,
/// e.g. "reconstruct.arap.tolerance".
void validate(const TransferOptions& options);

/// The options each stage runs with: `solver` (when set) and `num_threads`
/// (when > 0) written into every stage's own fields.
TransferOptions resolve(const TransferOptions& options);

/// Stages 1–7: everything but the reconstruction, reusable by any number of
/// reconstruct() calls.
struct PreparedTransfer {
  /// The patch the preparation was made from. Not owned: it must outlive
  /// every reconstruct() of this preparation.
  const Mesh* patch = nullptr;
  TransferOptions options;  ///< resolved (resolve()); progress kept
  SegmentResult segmentation;
  ThinPlateResult thin_plate;  ///< 𝒫
  FitResult fit;               ///< 𝒫′ = fit.fitted
  TransferTimings seconds;     ///< validate, segment, thin_plate, fit, prepare
  std::vector<std::string> warnings;
  std::vector<GateResult> gates;  ///< quality gates of stages 1–7
};

/// Validates the options (validate()), then segments the patch, builds its
/// thin-plate and fits it onto the base. `references` empty: automatic ones
/// (options.fit.auto_references). The patch must be a valid triangle disk
/// placed near the base; the base a valid manifold mesh.
PreparedTransfer prepare_transfer(const Mesh& patch, const Mesh& base,
                                  std::vector<Reference> references = {},
                                  const TransferOptions& options = {});

/// Stage 8 on a preparation: reconstructs P′ with `options` (its solver and
/// threads resolved against the preparation's TransferOptions as transfer()
/// does). Validates `options` first. The result carries copies of the
/// preparation's segmentation, thin-plate and fit, and its timings.
TransferResult reconstruct(const PreparedTransfer& prepared, const ReconstructOptions& options);
/// The same, reporting to `progress` (may be empty) instead of the
/// preparation's callback: for a preparation shared by several callers.
TransferResult reconstruct(const PreparedTransfer& prepared, const ReconstructOptions& options,
                           std::function<void(const std::string&)> progress);
/// The same with the preparation's reconstruction options and `method`.
TransferResult reconstruct(const PreparedTransfer& prepared, const std::string& method);

/// Transfers the detail of `patch` onto `base`: prepare_transfer, then
/// reconstruct with options.reconstruct.
TransferResult transfer(const Mesh& patch, const Mesh& base, std::vector<Reference> references = {},
                        const TransferOptions& options = {});

}  // namespace blend
