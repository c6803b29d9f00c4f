#pragma once
// The coarse skinning lattice: the stability variant of the reconstruction
// stage (paper §5 conclusion, "a coarser version of the thin-plate mesh that
// serves as skinning lattice"; DESIGN.md §1 stage 8).
//
// Steps (build_lattice, then deform_lattice):
//   1. Decimate. A copy of the thin-plate 𝒫 is simplified with OpenMesh's
//      decimater (priority: ModEdgeLengthT, shortest edge first, which
//      coarsens uniformly and so gives an isotropic lattice — the thin-plate
//      is smooth, so shape error is not what limits it; or ModQuadricT, the
//      classic Garland–Heckbert order; ModNormalFlippingT and
//      ModAspectRatioT as binary constraints so the lattice has no folded or
//      sliver triangles) down to `ratio`·n vertices (at least
//      `min_vertices`; locked boundary vertices on top). The decimater only collapses halfedges, so every
//      lattice vertex *is* a thin-plate vertex (Lattice::fine_vertex) at its
//      thin-plate position. Patch-boundary vertices are locked (never
//      collapsed) when keep_boundary is set, so the lattice covers the whole
//      patch.
//   2. Skin. Each fine vertex i is located in a lattice triangle through the
//      thin-plate's UV map (the thin-plate is a disk; the lattice's vertices
//      are a subset of its vertices, so the lattice triangulates the same UV
//      domain): barycentric weights w_i of its coarse triangle. Its offset
//      from the rest lattice, d_i = P_i − Σ_j w_ij c_j, is stored in the
//      lattice's local frame at w_i (below). Vertices the decimated UV
//      triangulation misses (boundary round-off, or a collapsed boundary when
//      keep_boundary is off) snap to the nearest coarse triangle with clamped
//      weights; the offset then carries the tangential remainder too, so the
//      rest pose is still reproduced exactly.
//   3. Deform. The lattice is fitted (rest c_j = 𝒫 at fine_vertex[j], fitted
//      = 𝒫′ there) and deformed with ARAP (solvers/deform/arap.h): lattice vertices
//      over smooth regions (fine_vertex ∈ I_smooth) are constrained to 𝒫′,
//      those over features are free (initial guess: 𝒫′).
//   4. Reconstruct. p′_i = Σ_j w_ij c′_j + R(w_i) d_i.
//
// The local frame. Every lattice vertex j gets a rotation R_j ∈ SO(3) from
// rest to deformed: the closest rotation (solvers::closest_rotation) to
// Σ_k (c′_k − c′_j)(c_k − c_j)ᵀ + ē_j² n′_j n_jᵀ over its one ring k, with
// n_j / n′_j the angle-weighted vertex normals of the rest / deformed
// lattice and ē_j² the ring's mean squared edge length (the normal term makes
// the fit well posed on flat rings). The frame of a point with barycentric
// weights w in a coarse triangle is R(w) = closest_rotation(Σ_j w_j R_j): the
// interpolated vertex frames, so it is continuous across coarse edges (the
// detail does not crease along the lattice's edges), and the identity at
// rest (so the offset's rest-frame coordinates are its world coordinates).
// A rigid motion of the constraints gives R_j = that rotation everywhere and
// reproduces the rigid motion exactly.
//
// Exactness on I_smooth (snap_smooth, default on): the stage's contract is
// p′_i = 𝒫′_i on smooth vertices, which a skinned lattice meets only up to
// its chordal error δ_i = 𝒫′_i − p′_i. The smooth vertices are set to 𝒫′,
// and the correction is carried to the feature vertices as a field on the
// lattice: per-lattice-vertex corrections Δ_j fitted by least squares to the
// δ_i of the smooth vertices (with a 1e-3 graph-Laplacian regularisation for
// lattice vertices that see no smooth vertex), applied through the skinning
// weights, Σ_j w_ij Δ_j. Being affine inside each coarse triangle, it stays
// smooth in space however bad the fine triangles are (a harmonic fill on the
// fine graph would not: it bends needle and cluster triangles over).
// LatticeResult::max_snap and max_snap_residual report δ and what the
// lattice field could not represent (a kink of that size at the smooth
// vertices).
//
// Errors: InvalidInput (sizes disagree, a constrained index out of range, no
// smooth vertex survives decimation, invalid options), TopologyError (the
// thin-plate is not a disk when no UV map is given: from parameterize()),
// SolverError (the lattice ARAP or the snap system fails).
#include <string>
#include <vector>

#include "libblend/pipeline/mapping.h"
#include "libblend/core/mesh.h"
#include "solvers/deform/arap.h"

namespace blend {

enum class LatticePriority {
  EdgeLength,  ///< shortest edge first (uniform, isotropic lattice; default)
  Quadric,     ///< smallest quadric error first (Garland & Heckbert 1997)
};

struct LatticeOptions {
  LatticePriority priority = LatticePriority::EdgeLength;
  /// Target lattice size as a fraction of the thin-plate's vertices that may
  /// be collapsed (the interior ones when keep_boundary), in (0, 1]; the
  /// locked boundary vertices come on top.
  double ratio = 0.08;
  /// … but at least this many collapsible vertices are kept (≥ 4). Capped
  /// at the fine count.
  int min_vertices = 64;
  /// Lock the patch-boundary vertices (the lattice keeps the whole boundary).
  bool keep_boundary = true;
  /// Binary decimation constraints: largest normal deviation per collapse
  /// (degrees, in (0, 180]) and smallest triangle aspect ratio allowed in
  /// the lattice (ModAspectRatioT's ratio, ≥ 1; 0 disables the module).
  double max_normal_deviation_deg = 30.0;
  double min_aspect_ratio = 6.0;
  /// ARAP options of the lattice deformation (backend, tolerance, threads).
  solvers::ArapOptions arap{};
  /// Snap the smooth vertices onto 𝒫′ and spread the correction (see the
  /// header comment).
  bool snap_smooth = true;
  /// Linear solver backend of the snap system.
  std::string snap_solver = "cholmod";
  /// Fallback search radius for vertices outside the coarse UV
  /// triangulation, in units of the UV map's bounding-box diagonal.
  double locate_tolerance = 0.05;
};

/// A lattice built from one thin-plate and skinned to one patch.
struct Lattice {
  Mesh coarse;                   ///< decimated thin-plate (rest positions c_j)
  std::vector<int> fine_vertex;  ///< lattice vertex j → thin-plate/patch vertex
  MatX3i coarse_faces;           ///< coarse triangles (#coarse faces × 3)
  /// Per fine vertex: its coarse triangle and barycentric weights.
  std::vector<int> face;
  MatX3 bary;
  /// Per fine vertex: rest offset d_i (world coordinates = rest-frame coordinates).
  MatX3 offset;
  int snapped_outside = 0;  ///< fine vertices outside the coarse UV triangulation
  double seconds_decimate = 0.0, seconds_skin = 0.0;
};

/// Decimates `thin_plate` (𝒫) and skins `patch` (P, same vertex numbering
/// and count) to it. `thin_plate_uv` is 𝒫's UV map (n×2, e.g.
/// FitResult::patch_uv.uv); empty: computed with parameterize(). Throws as
/// described in the header comment.
Lattice build_lattice(const Mesh& patch, const Mesh& thin_plate, const MatX2& thin_plate_uv,
                      const LatticeOptions& options = {});

struct LatticeResult {
  MatX3 positions;                ///< P′ (n×3)
  MatX3 lattice_positions;        ///< deformed lattice c′ (#coarse × 3)
  solvers::ArapResult arap;       ///< the lattice ARAP solve
  int constrained_lattice_vertices = 0;
  double max_snap = 0.0;          ///< max ‖δ_i‖ over the smooth vertices (0 without snapping)
  double max_snap_residual = 0.0; ///< max ‖δ_i − Σ_j w_ij Δ_j‖ over the smooth vertices
  double seconds_arap = 0.0, seconds_reconstruct = 0.0, seconds_snap = 0.0;
};

/// Deforms the lattice with its smooth vertices on `fitted` (𝒫′, n×3 rows
/// for every fine vertex) and reconstructs the fine patch. `smooth` is
/// I_smooth (sorted or not, unique, in range). Lattice vertices on a
/// `pinned` fine vertex are held on 𝒫′ too (the reconstruction stage passes
/// the features' tails, libblend/pipeline/detail_frames.h), but only the
/// smooth ones are snapped. Throws as described above.
LatticeResult deform_lattice(const Lattice& lattice, const Mesh& patch,
                             const Eigen::Ref<const MatX3>& fitted, const std::vector<int>& smooth,
                             const LatticeOptions& options = {},
                             const std::vector<int>& pinned = {});

}  // namespace blend
