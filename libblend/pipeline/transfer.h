#pragma once
// The whole detail transfer as one function (paper §3, figure 6; DESIGN.md
// §1 stages 1–8; issue 5 item 5):
//
//   segment (P → I_feature, I_smooth)                     libblend/pipeline/segment.h
//   → thin-plate (P, I_smooth → 𝒫)                       libblend/pipeline/thinplate.h
//   → fit (placement → region → parameterize → align → map: 𝒫 → 𝒫′)
//                                                          libblend/pipeline/fit.h
//   → reconstruct (P, 𝒫′, I_smooth → P′)                  libblend/pipeline/reconstruct.h
//
// Merging P′ into the base (stage 9) is not done here: P′ is returned as a
// separate mesh lying on the base (DESIGN.md's default "keep separate");
// stitch() (libblend/merge/stitch.h) or morph() (libblend/merge/morph.h)
// make one mesh of the base and this result.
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
  /// When non-empty, the linear solver backend of every stage (segment,
  /// thin-plate, parameterization, reconstruction), overriding theirs.
  std::string solver;
  /// Threads for the stages that use them (0: hardware, capped at 8).
  int num_threads = 0;
  /// Called with a line at the start and end of every stage (e.g. to log
  /// progress on stderr); may be empty.
  std::function<void(const std::string&)> progress;
};

struct TransferTimings {
  double validate = 0, segment = 0, thin_plate = 0, fit = 0, reconstruct = 0, total = 0;
  /// Part of `reconstruct`: the method's prepare() (its factorizations,
  /// which need only P, 𝒫 and I_smooth).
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
};

/// Transfers the detail of `patch` onto `base`. `references` empty:
/// automatic ones (options.fit.auto_references). The patch must be a valid
/// triangle disk placed near the base; the base a valid manifold mesh.
TransferResult transfer(const Mesh& patch, const Mesh& base, std::vector<Reference> references = {},
                        const TransferOptions& options = {});

}  // namespace blend
