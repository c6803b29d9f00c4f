#pragma once
// Feature-distortion metrics of a detail transfer (paper §4 and figure 14,
// where distortion is called "hard to be measured").
//
// Inputs (all with the patch's connectivity, vertex i the same point of the
// patch in each):
//   P  — the patch,            𝒫  — its thin-plate,
//   P′ — the blended patch,    𝒫′ — the fitted thin-plate on the base,
// plus the segmentation of P (its feature components) and optionally the
// base. docs/metrics.md describes every number; in short, per feature
// component:
//   * local-frame shape error: d_i = F_iᵀ (P_i − 𝒫_i) and d′_i = F′_iᵀ
//     (P′_i − 𝒫′_i), F_i = [t₁ t₂ n] the thin-plate's frame at vertex i
//     (n its angle-weighted vertex normal, t₁ the projection of the vertex's
//     first outgoing edge, so F and F′ correspond through the shared
//     connectivity); error e_i = ‖d′_i − d_i‖ / h with h = max_i ‖d_i‖ (the
//     feature's height); RMS and max over the component;
//   * tilt: the axis a = P[apex] − 𝒫[foot] (apex: the vertex of largest
//     normal offset d_i·n, the axis ending at the centroid of the vertices
//     within 1% of that offset; foot: the component vertex whose thin-plate point
//     is nearest to the centroid of the component's thin-plate points),
//     its angle to the normal at the foot before and after, and the angle
//     between the axis expressed in the foot's local frame before and after
//     (the tilt change — 0 for a rigid motion, θ for a feature leaned by θ);
//   * rigid residual: Kabsch-aligned RMS between the component's vertices
//     in P and in P′, over the component's diameter (bounding-box diagonal
//     in P).
// And over the whole patch:
//   * support stretch: quantiles of edge-length and face-area ratios 𝒫′/𝒫;
//     flipped faces of 𝒫′ (face normal against the 𝒫 face normal carried by
//     the best local rotation of the face's vertices' one-rings, 𝒫 → 𝒫′);
//   * distance from the fitted thin-plate's vertices to the base: an upper
//     bound of the point-to-surface distance (nearest point on the faces
//     around the k nearest base vertices); RMS and max (one-sided
//     Hausdorff), also over the patch's bounding-box diagonal.
#include <array>
#include <vector>

#include "libblend/core/mesh.h"
#include "libblend/pipeline/segment.h"

namespace blend {

/// Quantiles at 0, 0.05, 0.5, 0.95, 1 (nearest rank, blend::quantile).
using Quantiles5 = std::array<double, 5>;

struct ComponentDistortion {
  int vertices = 0;
  double height = 0.0;           ///< h = max ‖d_i‖ (before), length
  double diameter = 0.0;         ///< bounding-box diagonal of the component in P
  double shape_rms = 0.0;        ///< RMS of ‖d′_i − d_i‖ / h
  double shape_max = 0.0;        ///< max of ‖d′_i − d_i‖ / h
  int apex = -1;                 ///< vertex of largest normal offset
  int foot = -1;                 ///< thin-plate vertex under the centroid
  double tilt_before = 0.0;      ///< angle(axis, normal) on P/𝒫, degrees
  double tilt_after = 0.0;       ///< angle(axis, normal) on P′/𝒫′, degrees
  double tilt_change = 0.0;      ///< angle between local-frame axes, degrees
  /// The axis stands within kMaxAxisAngleDeg of the normal on the apex's
  /// side (toward +n for a bump, −n for a pit). When it does not, the apex
  /// lies off to the side of the foot (a relief spread over the whole
  /// component, a long scratch): the axis is mostly tangent and its angle
  /// change measures how the support bends between foot and apex, not a
  /// lean. Such components are left out of the tilt aggregates.
  bool has_axis = true;
  double rigid_residual = 0.0;   ///< Kabsch RMS(P → P′) / diameter
};

/// Largest angle, in degrees, between a component's axis and the normal on
/// its apex's side for the component to count in the tilt aggregates.
inline constexpr double kMaxAxisAngleDeg = 45.0;

struct SupportStretch {
  Quantiles5 edge_ratio{};  ///< ‖e′‖ / ‖e‖ over the edges of 𝒫′ vs 𝒫
  Quantiles5 area_ratio{};  ///< A′ / A over the faces
  int flipped_faces = 0;    ///< faces of 𝒫′ whose orientation flipped
  int degenerate_faces = 0; ///< faces of 𝒫 with zero area (excluded from area ratios)
};

struct BaseDistance {
  bool measured = false;  ///< false when no base was given
  double rms = 0.0;       ///< RMS over the fitted thin-plate's vertices
  double max = 0.0;       ///< one-sided Hausdorff 𝒫′ → base (upper bound)
  double rms_relative = 0.0;  ///< rms / bounding-box diagonal of 𝒫′
  double max_relative = 0.0;  ///< max / bounding-box diagonal of 𝒫′
};

struct DistortionMetrics {
  std::vector<ComponentDistortion> components;  ///< as SegmentResult::components
  // Aggregates over the components (0 when there are none).
  double shape_rms = 0.0;          ///< RMS over all feature vertices (each / its h)
  double shape_max = 0.0;
  /// Over the components with an axis (ComponentDistortion::has_axis), in
  /// degrees; NaN (null in JSON) when no component has one.
  double tilt_change_max = 0.0;
  double tilt_change_mean = 0.0;
  int tilt_components = 0;         ///< components with an axis
  double rigid_residual_max = 0.0;
  double rigid_residual_mean = 0.0;
  SupportStretch stretch;
  BaseDistance base;
  /// Per vertex of P: ‖d′_i − d_i‖ / h of its component (the shape error
  /// before its RMS and max), 0 on the smooth vertices. Not in the JSON form.
  std::vector<double> vertex_shape_error;
};

struct DistortionOptions {
  /// Base vertices whose incident faces are searched for the nearest point
  /// (≥ 1; 1 is a cheap looser bound).
  int base_neighbours = 8;
};

/// Measures the distortion of a transfer. P, thin_plate (𝒫), blended (P′)
/// and fitted (𝒫′) must have the same vertex count and faces (checked on
/// counts); `segmentation` is P's; `base` may be null (no base distance).
/// A component of height 0 (flat) gets shape errors 0.
/// Throws InvalidInput on mismatched sizes, a component with an
/// out-of-range vertex, or non-finite coordinates.
DistortionMetrics measure_distortion(const Mesh& P, const Mesh& thin_plate, const Mesh& blended,
                                     const Mesh& fitted, const SegmentResult& segmentation,
                                     const Mesh* base = nullptr,
                                     const DistortionOptions& options = {});

}  // namespace blend
