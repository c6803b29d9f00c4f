#pragma once
// Fitting the thin-plate onto the base (paper §3.2, figures 9–12; DESIGN.md
// stages 3–7): placement references → base region → ARAP parameterization of
// thin-plate and region → 2-D alignment → barycentric mapping. The result is
// the fitted thin-plate 𝒫′: the thin-plate's connectivity with every vertex
// on the base surface.
//
// Automatic growth: when aligned thin-plate vertices fall outside the region's
// UV map, the region grows by what is missing — its radii (or rings) by
// 1.25 × the overhang (the largest UV distance of an outside vertex from the
// region) plus one mean base edge, and at least by grow_factor — and is
// flattened, aligned and mapped again, until the patch fits, the region stops
// being a disk (it wraps around a handle or a thin part, reaches a second
// boundary, or covers the closed base), stops growing (it holds all the base
// it can reach) or max_growths growths were made. Footprint seeds left out of
// the region's piece (the far side of a thin part) are dropped; automatic
// references there are dropped too (with a warning) while at least half and
// at least 3 remain. A starting region that is no disk
// is shrunk (radii × 0.75, at most 6 times) to the largest ball that is one.
// FitResult::region_growths / region_shrinks say what it took. When the
// patch still does not fit: with project_outside, up to that share of the
// thin-plate's vertices snap onto the region's rim (a warning with their
// count); otherwise CannotFit, which says why and estimates the largest
// patch that would fit there (the region's inner radius around the aligned
// footprint's centroid over the footprint's outer radius, × the patch size).
//
// Orientation: when the patch's normals face away from the base's at the
// references (mean cosine < 0), the thin-plate's faces are reversed before
// flattening, so that its UV map is not the mirror image of the region's;
// FitResult::patch_flipped says so and `fitted` carries the reversed faces.
//
// Errors carry the stage's name: "placement: ...", "region: ...",
// "parameterize (patch): ...", "align: ...", "map: ...".
#include <string>
#include <vector>

#include "libblend/pipeline/mapping.h"
#include "libblend/core/mesh.h"
#include "libblend/pipeline/parameterize.h"
#include "libblend/pipeline/placement.h"
#include "libblend/pipeline/region.h"
#include "libblend/pipeline/align.h"

namespace blend {

enum class AlignMethod {
  Procrustes,  ///< closed-form rigid (the paper)
  Ceres,       ///< solvers::align_2d with options.align (scale / stretch / warp, robust loss)
};

struct FitOptions {
  /// Used when no references are given.
  AutoReferenceOptions auto_references{};
  /// Region method; for Geodesic the radius is set from the thin-plate (see
  /// geodesic_margin), for Rings `region.rings` is the starting ring count.
  RegionOptions region{};
  /// Geodesic radius = (1 + margin) × the thin-plate's largest edge-path
  /// distance from its reference vertices.
  double geodesic_margin = 0.25;
  /// Geodesic only: seed the region from the thin-plate's footprint (the
  /// nearest base vertex of every thin-plate vertex, plus the references'
  /// seeds), each with radius footprint_margin × the thin-plate's bounding-box
  /// diagonal, instead of from the references alone. The region then hugs the
  /// patch (references clustered along a line of contact otherwise give a
  /// region several times the footprint); where the projection underestimates
  /// the wrapped extent (a flat patch on a curved base) automatic growth
  /// makes up for it.
  bool footprint_region = true;
  double footprint_margin = 0.1;
  /// Growths at most (a safety cap: growth stops earlier when the patch
  /// fits or the region stops being a disk).
  int max_growths = 12;
  /// The least factor by which one growth enlarges the radii or rings.
  double grow_factor = 1.2;
  /// Share of the thin-plate's vertices that may stay outside the largest
  /// region and be snapped onto its rim (with a warning); 0: none, the fit
  /// fails with CannotFit instead.
  double project_outside = 0.0;
  /// Options of both flattenings. LSCM start for the base region (exact for
  /// developable pieces, so ARAP needs few iterations; falls back to Tutte
  /// when it flips a triangle); Anderson-accelerated ARAP iterations
  /// (history 5; docs/parameterization.md), anderson = 0 for the plain ones.
  ParameterizeOptions parameterize{.arap = {.init = solvers::ArapInit::lscm, .anderson = 5}};
  /// The thin-plate's start, replacing parameterize.arap.init for it: the
  /// projection onto its least-squares plane (a thin-plate is nearly flat,
  /// so this is nearly an isometry and costs no linear solve; it falls back
  /// to LSCM, then Tutte, if a triangle flips). At 1M vertices it saves the
  /// LSCM factorization of a 2n × 2n system (docs/fitting.md).
  solvers::ArapInit patch_init = solvers::ArapInit::plane;
  /// The thin-plate's flattening stops once its normalised ARAP energy is
  /// at most this (replacing parameterize.arap.energy_tolerance for it; ≥ 0):
  /// 1e-8 is an RMS strain of about 1e-4, far below the alignment's
  /// residual. A nearly flat thin-plate whose projection is within it needs
  /// no factorization and no iteration (docs/fitting.md).
  double patch_energy_tolerance = 1e-8;
  AlignMethod align_method = AlignMethod::Procrustes;
  solvers::AlignOptions align{};
  MapOptions map{};
};

/// Seconds per fit step; `region` counts the region's sizing (the footprint
/// seeds and radii) and every extraction.
struct FitTimings {
  double placement = 0, region = 0, parameterize_patch = 0, parameterize_region = 0, align = 0,
         map = 0, total = 0;
};

struct FitResult {
  Mesh fitted;                       ///< 𝒫′ (thin-plate connectivity, on the base)
  std::vector<Reference> references;
  bool auto_references = false;
  /// How well the references pin the rotation: their spread in the patch's
  /// UV map (rms, and aspect 0: collinear … 1: round), before alignment.
  solvers::ReferenceSpread reference_spread;
  int region_shrinks = 0;            ///< shrinks of a starting region that was no disk
  int projected_outside = 0;         ///< thin-plate vertices snapped onto the rim
  std::vector<std::string> warnings;
  bool patch_flipped = false;
  Region region;
  int region_growths = 0;
  double region_radius = 0.0;        ///< geodesic radius used (Geodesic)
  int region_rings = 0;              ///< rings used (Rings)
  ParameterizeResult patch_uv, region_uv;
  MatX2 aligned_uv;                  ///< 𝒫′_uv (thin-plate UV after alignment)
  solvers::AlignResult alignment;    ///< Procrustes results are reported in the same form
  MapResult map;
  FitTimings seconds;
};

/// Fits `thin_plate` onto `base`. `references` empty: automatic ones
/// (options.auto_references). The thin-plate must be a topological disk;
/// the base a valid manifold mesh.
FitResult fit_thin_plate(const Mesh& thin_plate, const Mesh& base,
                         std::vector<Reference> references = {},
                         const FitOptions& options = {});

/// Reverses every face's vertex order (same vertices).
Mesh reversed_faces(const Mesh& mesh);

}  // namespace blend
