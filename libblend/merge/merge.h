#pragma once
// Stage 9 as one call: the blended patch P′ and the base made one mesh, by
// stitching (libblend/merge/stitch.h: cut the footprint out of the base,
// fill the gap) or morphing (libblend/merge/morph.h: move the base onto P′,
// optionally refining it under the footprint first).
//
//   TransferResult t = transfer(patch, base);
//   MergeResult m = merge(base, t, {.method = MergeMethod::Morph, .refine_to_patch = true});
//
// Errors: InvalidOption for a bad option (checked before any work, named by
// its JSON path: "stitch.band"), then those of stitch() / morph().
#include <optional>
#include <string>
#include <vector>

#include "libblend/analysis/quality.h"
#include "libblend/merge/morph.h"
#include "libblend/merge/stitch.h"

namespace blend {

enum class MergeMethod {
  Stitch,  ///< cut the base and fill the gap
  Morph,   ///< move the base's vertices onto P′
};

struct MergeOptions {
  MergeMethod method = MergeMethod::Stitch;
  StitchOptions stitch{};
  MorphOptions morph{};
  /// Morph: refine the base under the footprint to the fitted patch's mean
  /// edge length (refine_edge_for), overriding morph.refine_edge.
  bool refine_to_patch = false;
  /// Also measure the merged mesh: its quality report (and, for morph, the
  /// deviation from P′). Costs AABB-tree queries over the whole mesh.
  bool measure = false;
};

struct MergeResult {
  Mesh mesh;  ///< the base and P′ as one mesh
  MergeMethod method = MergeMethod::Stitch;
  /// The stitch's report (its mesh moved into `mesh`), for Stitch.
  std::optional<StitchResult> stitch;
  /// The morph's report (its mesh moved into `mesh`), for Morph.
  std::optional<MorphResult> morph;
  double refine_edge = 0.0;      ///< morph: the edge length refined to (0: none)
  double patch_mean_edge = 0.0;  ///< mean edge length of the fitted patch 𝒫′
  std::optional<MorphDeviation> deviation;  ///< morph with measure
  std::optional<QualityReport> quality;     ///< with measure
  std::vector<std::string> warnings;
  double seconds = 0.0;
};

/// Checks every option; throws InvalidOption naming the first bad one.
void validate(const MergeOptions& options);

/// Merges `transfer.blended` into `base` (`transfer` must come from a
/// transfer onto this same base).
MergeResult merge(const Mesh& base, const TransferResult& transfer,
                  const MergeOptions& options = {});

}  // namespace blend
