#pragma once
// Stage 1 of the pipeline (paper §3.1 "Segmentation of the patch", eqs. 5–9,
// figure 7; DESIGN.md §1 stage 1): split a patch's vertices into a feature
// set (high-frequency detail) and a smooth set.
//
// Method, with DESIGN.md's sign conventions (L negative semi-definite, M the
// lumped mass matrix):
//   1. one implicit smoothing step (M − tL) S = M P, t = λ·h̄² (h̄ the mean
//      edge length), with the patch-boundary vertices held at P by default
//      (fix_boundary; a free boundary drifts inwards by ~2λh̄ and would look
//      like detail);
//   2. E = P − S; F_d(i) = ‖E_i‖ and F_r(i) = the normal rotation at i
//      (radians): by default the smallest angle between the face normals of
//      P and S over the faces around i (RotationMeasure::FaceMin; the paper
//      allows per-face measures), or the angle between the vertex normals
//      (VertexNormals);
//   3. robust normalisation F̂ = min(F / s, 1), s = max(percentile_p(F),
//      min_scale_fraction · max F) (so that a handful of spikes does not
//      flatten the rest and a tiny feature fraction does not amplify the
//      flat area's round-off);
//   4. R = max(F̂_d, F̂_r) (default, ScoreCombination::Max) or the paper's
//      and DESIGN.md's mean (F̂_d + F̂_r)/2 (Mean), in [0, 1];
//      I_feature = {R > τ};
//   5. clean-up, in this order: drop feature components with fewer than
//      min_component_size vertices; fill smooth islands enclosed by a
//      feature (a plateau such as the top of an extruded cage is flat, so
//      its interior scores 0; the dip of the mean score inside a Gaussian
//      bump, too); erode by `erode` rings (the scores of a sharp feature
//      reach about one ring beyond it); dilate by `dilate` rings; force
//      patch-boundary vertices smooth;
//   6. height refinement (refine, default on): grow each feature component
//      by max(refine_rings, ⌈refine_growth · its half-width in rings⌉) rings
//      into a region D (boundary excluded), fill D with the thin-plate B of
//      thinplate.h (P held outside D), and take as features the vertices of
//      D whose height |(P − B)·n_B| exceeds refine_fraction of the peak
//      height of their connected part of D, plus the feet of walls (region
//      vertices of a face steeper than wall_angle_deg against B that touches
//      such a vertex); components smaller than min_component_size are
//      dropped again. The score decides *where* the features are, the
//      height decides their extent: on a narrow feature the smoothing's
//      response spreads a ring beyond the footprint and vanishes at faded
//      ends, while the height is the detail itself. The dilation and the
//      boundary forcing of step 5 run after it.
//
// The defaults maximise the IoU against the synthetic generators' ground
// truth (docs/segmentation.md has the table;
// refine_fraction = 0.02 is the generators' mask level, 2 % of the peak): the max
// combination has no dip inside a bump, so one threshold serves bumps,
// cages and scratches; face-min rotation and one ring of erosion keep sharp
// features (cages) from growing by a ring.
//
// Patches that are not a single-boundary disk (documented behaviour): every
// connected component is segmented independently (the operators are
// block-diagonal); the boundary loops of holes are treated like the outer
// boundary (held in the smoothing, forced smooth); islands are filled per
// component (a component without boundary keeps its largest smooth region).
// Such patches get a line in SegmentResult::warnings; set require_disk to
// refuse them instead.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "solvers/linear/linear_solver.h"

namespace blend {

/// How the patch is split into features and the smooth part (step 6).
enum class SplitMethod {
  /// The paper's: the thresholded score alone (no height refinement).
  paper,
  /// One height refinement at refine_fraction of each region's peak.
  height,
  /// The height refinement repeated at capture_fraction, each pass growing
  /// the features into the tails that still stand off the fill, until no
  /// vertex is added (at most capture_rings rings beyond the first pass):
  /// the whole of a long-tailed feature goes into the detail, and the
  /// thin-plate does not rise under it (docs/segmentation.md). A pass keeps
  /// the last fill while every vertex it may add lies in that fill's region,
  /// and grows a new region from the set otherwise.
  whole,
};

/// How F̂_d and F̂_r combine into R.
enum class ScoreCombination {
  Max,   ///< R = max(F̂_d, F̂_r)
  Mean,  ///< R = (F̂_d + F̂_r)/2 (paper eq. 8 up to the factor, DESIGN.md)
};

/// How the normal rotation F_r is measured.
enum class RotationMeasure {
  FaceMin,        ///< min over the vertex's faces of the face-normal angle
  VertexNormals,  ///< angle between the angle-weighted vertex normals
};

struct SegmentOptions {
  /// Smoothing time in units of h̄²: t = lambda · h̄² (h̄ = mean edge
  /// length; relative, so resolution-independent in rings), > 0.
  double lambda = 0.25;
  /// Threshold τ on R ∈ [0, 1]: a vertex is a feature when R > τ. In [0, 1).
  double threshold = 0.12;
  ScoreCombination combine = ScoreCombination::Max;
  RotationMeasure rotation = RotationMeasure::FaceMin;
  /// Percentile (in (0, 1]) of F_d and F_r used as their normalisation scale.
  double percentile = 0.99;
  /// The scale is at least this fraction (in [0, 1]) of the field's maximum.
  double min_scale_fraction = 0.1;
  /// Feature components (after thresholding) with fewer vertices are
  /// dropped (≥ 1; 1 keeps everything).
  int min_component_size = 4;
  /// Rings of erosion after filling (≥ 0).
  int erode = 1;
  /// Rings of dilation after erosion (≥ 0). Raise it to give the thin-plate
  /// more room around each feature.
  int dilate = 0;
  /// Step 6: the split (SplitMethod). height and whole replace the feature
  /// set by the vertices that stand off the thin-plate of the grown feature
  /// region by more than a fraction of that region's peak.
  SplitMethod split = SplitMethod::whole;
  /// height: the fraction (in (0, 1)) of a region's peak height above which
  /// a vertex is a feature.
  double refine_fraction = 0.02;
  /// whole: the fraction (in (0, 1)) of the peak, for every pass. The
  /// thin-plate rises under a feature by a few times the tail height left
  /// at its border (the fill continues the tail's slope): with 0.0015 it
  /// stays within 1% of the height of Gaussian bumps (docs/segmentation.md).
  double capture_fraction = 0.0015;
  /// whole: the most rings (≥ 0) the repeated passes add beyond the first
  /// one, so that noise on a scanned patch cannot spread the features over
  /// all of it.
  int capture_rings = 12;
  /// Minimum rings (≥ 1) by which each feature component is grown into the
  /// plate's free region.
  int refine_rings = 3;
  /// Each component is grown by at least this multiple (in [0, 10]) of its
  /// half-width in rings, so the plate's rim clears a wide feature's tail.
  double refine_growth = 0.5;
  /// Faces steeper than this (degrees, in (0, 90]) against the plate that
  /// touch a feature vertex bring their vertices in (the foot of a wall).
  double wall_angle_deg = 60.0;
  /// Fill smooth regions enclosed by the feature set (not reaching the
  /// patch boundary) into the feature set.
  bool fill_holes = true;
  /// Patch-boundary vertices are always smooth (the thin-plate needs them
  /// fixed). A feature component next to the boundary gets a warning.
  bool force_boundary_smooth = true;
  /// Hold the patch boundary at P during the smoothing step.
  bool fix_boundary = true;
  /// Throw TopologyError unless the patch is one component with one
  /// boundary loop (a topological disk).
  bool require_disk = false;
  /// Linear solver backend for the smoothing system (make_linear_solver
  /// name). The system M − tL with t = λh̄² is close to the mass matrix
  /// (condition number a few units on a fair mesh), so the default is
  /// Jacobi-preconditioned CG: a handful of iterations, no factorization.
  /// The height refinement's thin-plate uses `refine_solver`.
  std::string solver = "cg-jacobi";
  /// Iteration cap of an iterative smoothing backend (0: its default, 2n).
  /// If the default cg-jacobi does not converge the step is redone with
  /// cholmod and SegmentResult::warnings says so; any other backend that
  /// does not converge is an error.
  int smoothing_max_iterations = 0;
  /// Linear solver backend for the refinement's thin-plate (a bi-Laplacian:
  /// a direct backend).
  std::string refine_solver = "cholmod";
  /// Threads of the linear solves (the refinement's separate plates are
  /// factored in parallel); 0: hardware concurrency, at most 8. The result
  /// does not depend on it.
  int num_threads = 0;
};

/// One connected feature component (through mesh edges).
struct FeatureComponent {
  std::vector<int> vertices;     ///< sorted vertex indices
  /// A member is on or next to a boundary vertex; with the height and
  /// whole splits only members higher than refine_fraction of the
  /// component's peak count (a tail below that reaching the boundary does not).
  bool touches_boundary = false;
  double max_score = 0.0;        ///< max R over its vertices
};

struct SegmentDiagnostics {
  double mean_edge_length = 0.0;  ///< h̄
  double time_step = 0.0;         ///< t = λ h̄²
  double scale_displacement = 0.0;  ///< normalisation scale of F_d (length)
  double scale_rotation = 0.0;      ///< normalisation scale of F_r (radians)
  /// Quantiles of R at 0, 0.5, 0.9, 0.99, 1.
  std::array<double, 5> score_quantiles{};
  int above_threshold = 0;   ///< |{R > τ}| before clean-up
  int dropped_small = 0;     ///< vertices removed as small components
  int removed_erosion = 0;   ///< vertices removed by erosion
  int added_dilation = 0;    ///< vertices added by dilation
  int added_fill = 0;        ///< vertices added by filling enclosed islands
  int removed_boundary = 0;  ///< boundary vertices forced smooth
  bool refined = false;      ///< the height refinement ran (split height or whole, and a plate could be built)
  int capture_passes = 0;    ///< whole: refinement passes after the first
  int capture_added = 0;     ///< whole: vertices those passes added (net)
  int refine_region = 0;     ///< free vertices of the refinement's (last) thin-plate
  int refine_factorizations = 0;  ///< thin-plates the refinement solved (whole: ≤ 1 + capture_passes)
  int refine_rings_max = 0;  ///< largest growth (rings) of a component
  int refine_added = 0;      ///< vertices the refinement added
  int refine_removed = 0;    ///< vertices the refinement removed
  int refine_wall_feet = 0;  ///< of the added/kept ones, feet of a wall
  double refine_solve_residual = 0.0;  ///< relative residual of the plate solve
  int mesh_components = 0;   ///< connected components of the patch
  int boundary_loops = 0;    ///< boundary loops of the patch
  solvers::SolveReport smoothing_solve;  ///< residual of (M − tL)S = MP
  double seconds_smoothing = 0.0;  ///< operators + factor + solve
  double seconds_scores = 0.0;     ///< normals, F_d, F_r, R
  double seconds_cleanup = 0.0;   ///< includes seconds_refine
  double seconds_refine = 0.0;    ///< height refinement (plate factor + solve)
  double seconds_total = 0.0;
};

struct SegmentResult {
  std::vector<double> score;            ///< R per vertex, in [0, 1], finite
  std::vector<double> displacement;     ///< F_d per vertex (before normalisation)
  std::vector<double> rotation;         ///< F_r per vertex, radians
  /// |(P − B)·n_B| per vertex against the refinement's plate B (0 outside
  /// its region or without refinement).
  std::vector<double> height;
  MatX3 smoothed;                       ///< S (n×3)
  std::vector<std::uint8_t> is_feature; ///< 1 for I_feature, per vertex
  std::vector<int> feature;             ///< I_feature, sorted
  std::vector<int> smooth;              ///< I_smooth, sorted
  std::vector<FeatureComponent> components;  ///< ordered by smallest vertex
  std::vector<std::string> warnings;    ///< e.g. a component touching the boundary
  SegmentDiagnostics diagnostics;
};

/// Segments `patch` (paper §3.1, eqs. 5–9). See the header comment for the
/// method.
///
/// Throws
///  * InvalidInput: invalid options (each named); an empty patch; NaN/Inf
///    coordinates, degenerate faces or isolated vertices (via validate);
///    no vertex with R > τ (the message quotes R's quantiles and suggests a
///    lower τ); every vertex with R > τ (suggests a higher τ); a feature set
///    emptied by the clean-up, or covering every vertex after it.
///  * TopologyError: non-manifold / inconsistently oriented patch; with
///    require_disk, a patch that is not a single-boundary disk.
///  * SolverError: the smoothing system could not be factored.
/// Never returns NaN scores: a perfectly flat patch (all F below round-off)
/// has R ≡ 0 and so throws the no-feature error.
SegmentResult segment(const Mesh& patch, const SegmentOptions& options = {});

/// Quantile q ∈ [0, 1] of `values` (nearest rank on the sorted values,
/// index round(q·(n−1))); 0 for an empty vector.
double quantile(std::vector<double> values, double q);

}  // namespace blend
