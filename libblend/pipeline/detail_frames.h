#pragma once
// The detail layer carried in the thin-plate's local frames (the classic
// multiresolution transfer): D_i = P_i − 𝒫_i is rotated by the rotation R_i
// that best takes 𝒫's one-ring at i onto 𝒫′'s (the ARAP local fit of the
// support's deformation), giving Q_i = 𝒫′_i + R_i D_i. Q keeps every
// vertex's height above the support and is upright wherever 𝒫′ bends, but
// it is not rigid: a tall, narrow feature widens or narrows with the offset.
//
// The ARAP reconstruction holds a feature's tails at Q (tail_anchors):
// vertices whose height above 𝒫 is at most a fraction of the peak they
// climb to. The rigid core is then only the part of the feature that
// stands out, so a wide, long-tailed feature neither sinks into a convex base
// by the sagitta of its whole footprint nor tilts when little of the patch is
// smooth (docs/metrics.md).
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

/// Feature vertices (the complement of `smooth`, sorted) whose height
/// |n_i · (P_i − 𝒫_i)| above the thin-plate is at most `fraction` of their
/// peak's (n_i: 𝒫's vertex normal). A vertex's peak is the local maximum it
/// reaches by steepest ascent through feature vertices, so a small feature
/// joined to a tall one down their tails keeps its own top free. Peaks are
/// never anchors. fraction ≤ 0 gives none. InvalidInput when the thin-plate
/// does not match the patch or fraction is not finite.
std::vector<int> tail_anchors(const Mesh& patch, const Mesh& thin_plate,
                              const std::vector<int>& smooth, double fraction);

/// Q_i = 𝒫′_i + R_i (P_i − 𝒫_i) for each i in `vertices` (rows in that
/// order), R_i the closest rotation to Σ_j (𝒫′_j − 𝒫′_i)(𝒫_j − 𝒫_i)ᵀ over
/// the one-ring of i. `fitted` is 𝒫′ (n×3). InvalidInput on sizes that
/// disagree or an index out of range.
MatX3 transported_detail(const Mesh& patch, const Mesh& thin_plate,
                         const Eigen::Ref<const MatX3>& fitted, const std::vector<int>& vertices);

}  // namespace blend
