#pragma once
// Quality gates of a transfer: after each stage, measured numbers checked
// against stated thresholds, so that a transfer that ran but produced
// something dubious says so instead of passing silently. A failed gate is a
// warning (TransferResult::warnings, "quality: ...") and a GateResult with
// passed = false; the blend program's --strict turns any failure into exit
// code 7. docs/quality-gates.md lists every gate.
//
//   gate                 stage        measures
//   height_field         patch        area share of patch faces facing away
//                                     from its mean normal (a patch that is
//                                     no height field over its mean plane)
//   feature_share        segment      share of patch vertices marked feature
//   feature_boundary     segment      share of the patch boundary next to
//                                     features (detail cut off there)
//   flatten_area         fit          95% quantile of the area distortion
//                                     max(r, 1/r) of each flattening
//   flatten_angle        fit          95% quantile of the angle distortion
//                                     σ1/σ2 of each flattening
//   flatten_flips        fit          flipped UV triangles
//   flatten_stopped      fit          a line search that stopped "blocked"
//   mapped_stretch       fit          95% quantile of max(r, 1/r) over the
//                                     edge-length ratios 𝒫′/𝒫
//   projected_outside    fit          thin-plate vertices snapped onto the
//                                     region's rim
#include <string>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

struct PreparedTransfer;

struct QualityGateOptions {
  bool enabled = true;
  /// height_field: most area share of faces facing away from the mean normal.
  double max_facing_away = 0.01;
  /// feature_share: most share of the patch's vertices marked feature.
  double max_feature_share = 0.9;
  /// feature_boundary: most share of the patch's boundary vertices next to
  /// a feature vertex.
  double max_feature_boundary = 0.5;
  /// flatten_area / flatten_angle: largest 95% quantiles (1: undistorted).
  double max_area_distortion = 2.0;
  double max_angle_distortion = 2.0;
  /// flatten_flips: most flipped UV triangles per flattening.
  int max_flips = 0;
  /// mapped_stretch: largest 95% quantile of the edge stretch 𝒫′/𝒫.
  double max_mapped_stretch = 1.5;
};

struct GateResult {
  std::string name;    ///< e.g. "flatten_area"
  std::string stage;   ///< patch, segment, fit
  double value = 0.0;
  double threshold = 0.0;
  bool passed = true;
  std::string message;  ///< what was measured, and what it means when failed
};

/// Area share of faces whose normal faces away from the area-weighted mean
/// normal (0 for a height field over the mean plane; about 0.5 for a closed
/// surface).
double facing_away_share(const Mesh& mesh);

/// The patch's gate (height_field), known before any stage runs.
GateResult height_field_gate(const Mesh& patch, const QualityGateOptions& options);

/// The gates of stages 2–7 (every gate but height_field) on a preparation.
/// prepare_transfer() puts height_field_gate() and these, in this order,
/// into PreparedTransfer::gates (nothing when options.enabled is false).
std::vector<GateResult> stage_gates(const Mesh& patch, const PreparedTransfer& prepared,
                                    const QualityGateOptions& options);

}  // namespace blend
