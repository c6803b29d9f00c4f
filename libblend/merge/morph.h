#pragma once
// Merging by morphing (paper §4 "Stitching vs Morphing", figure 16;
// DESIGN.md §1 stage 9): the base keeps its connectivity and the base
// vertices inside the patch's footprint are moved onto the blended patch P′
// through barycentric coordinates in UV. Optionally the base is first refined
// inside the footprint (midpoint edge splits, longest edge first, until no
// edge there is longer than refine_edge), so that P′'s features are
// represented by base vertices instead of being creased by coarse base
// triangles (the loss the paper's figure 16 shows).
//
// Frames. The transfer's fit flattened the base region (fit.region_uv.uv, one
// row per region vertex) and aligned the thin-plate's UV into the same plane
// (fit.aligned_uv, one row per patch vertex). A base vertex is inside the
// footprint when its region UV lies in a triangle of the aligned patch UV
// triangulation (within `tolerance`); it moves to Σ w_j P′_j with that
// triangle's barycentric weights w. Vertices added by refinement get the
// linear interpolation of their edge's UV (the region's UV map is linear on
// each base triangle, so they lie where the map puts them) and the edge's 3-D
// midpoint (on the base surface) before morphing.
//
// Refinement is local: an edge is split only when it is longer than
// refine_edge and one of its faces is a region face that overlaps the
// footprint (one of its vertices is inside, or a patch vertex lies in it).
// Splits never create non-manifold geometry, a closed base stays closed and
// the Euler characteristic is unchanged. Base vertices keep their indices
// (0 … n−1); added vertices and faces come after the base's.
//
// Errors (InvalidInput, message starting with "morph: "):
//   * options: refine_edge negative or not finite, tolerance negative,
//     max_added_vertices < 0;
//   * a transfer that does not belong to `base` (region indices out of range,
//     region positions differing from the base's), or whose arrays disagree
//     (UV rows vs vertex counts, non-finite P′ or UV), or an empty transfer;
//   * patch vertices outside the base region's UV map, or the footprint
//     reaching the region's boundary (a region boundary vertex inside it):
//     base vertices outside the region would then be needed too — grow the
//     region (FitOptions::footprint_margin / geodesic_margin);
//   * refine_edge so small that more than max_added_vertices would be added
//     (estimated from the footprint's area before any work, and enforced
//     while splitting); the message gives the patch's edge length.
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "libblend/pipeline/transfer.h"

namespace blend {

struct MorphOptions {
  /// > 0: split base edges inside (or crossing) the footprint longer than
  /// this (absolute length, base units) before morphing; 0: no refinement.
  /// refine_edge_for(transfer) gives the patch's own resolution.
  double refine_edge = 0.0;
  /// Hard cap on the vertices refinement may add.
  int max_added_vertices = 5'000'000;
  /// Base vertices outside the footprint by less than tolerance × the
  /// aligned patch UV's bounding-box diagonal count as inside (round-off on
  /// the footprint's boundary).
  double tolerance = 1e-9;
};

/// factor × the mean edge length of the fitted thin-plate 𝒫′
/// (transfer.fit.fitted): the patch's resolution measured on the base.
/// Throws InvalidInput when the transfer has no fitted mesh or factor ≤ 0.
double refine_edge_for(const TransferResult& transfer, double factor = 1.0);

struct MorphResult {
  Mesh mesh;                       ///< the base, morphed (and refined inside the footprint)
  std::vector<int> moved;          ///< vertices of `mesh` moved onto the patch (ascending)
  int vertices_added = 0;          ///< by refinement (= edge splits)
  int faces_added = 0;             ///< by refinement
  /// Faces of `mesh` whose three vertices were moved (the morphed footprint).
  int footprint_faces = 0;
  /// Faces with a moved vertex whose normal turned by more than 90° from the
  /// base's (a fold; reported, and a warning when > 0).
  int flipped_faces = 0;
  /// Longest edge of the faces that overlap the footprint, after refinement.
  double max_footprint_edge = 0.0;
  std::vector<std::string> warnings;
  double seconds_refine = 0.0, seconds_morph = 0.0;
};

/// Morphs `base` onto the blended patch. `transfer`: the result of
/// blend::transfer(patch, base, ...) on this same base (uses
/// transfer.blended, transfer.fit.fitted's faces, transfer.fit.region,
/// transfer.fit.region_uv.uv and transfer.fit.aligned_uv). See the file
/// comment for the contract and the errors.
MorphResult morph(const Mesh& base, const TransferResult& transfer, const MorphOptions& options = {});

/// How well the morphed base reproduces P′ (one-sided distances to the
/// triangle surfaces, sampled at vertices, edge midpoints and face centroids).
struct MorphDeviation {
  /// max over P′ of the distance to the morphed mesh: features lost or
  /// creased by coarse base triangles show up here.
  double patch_to_mesh = 0.0;
  /// max over the morphed footprint faces (all three vertices moved) of the
  /// distance to P′.
  double mesh_to_patch = 0.0;
  double hausdorff = 0.0;  ///< max of the two
  double rms = 0.0;        ///< RMS of the P′ → morphed samples
  /// max over P′ of the distance to the original base: the feature height
  /// the deviation is to be compared with.
  double feature_height = 0.0;
  double relative() const { return feature_height > 0 ? hausdorff / feature_height : 0.0; }
};

/// Measures `morphed` (morph()'s result for base and transfer) against
/// transfer.blended. O((n + m) log m) with AABB trees.
MorphDeviation morph_deviation(const Mesh& base, const TransferResult& transfer,
                               const MorphResult& morphed);

}  // namespace blend
