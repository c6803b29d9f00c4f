#pragma once
// Displacement maps: the detail layer P − 𝒫 of a patch, sampled
// over the thin-plate's UV map into a float image, and applied back onto a
// region of any base mesh. Features can then be kept in a repository as
// images (io/exr.h reads and writes them as OpenEXR files).
//
// Frame convention ("tangent-uv"). At every vertex of a parameterized
// surface (the thin-plate 𝒫 when exporting, the base region when applying):
//   n   = unit vertex normal (angle-weighted face normals, geometry.h);
//   t_u = unit tangent along the parameterization's u direction: the
//         area-weighted mean of the incident faces' ∂x/∂u, projected onto the
//         plane ⟂ n and normalised;
//   t_v = n × t_u.
// F = [t_u t_v n] is orthonormal and right-handed; because every UV map of
// libblend keeps the orientation of the normals (parameterize.h), t_v points
// along +∂x/∂v. A vertex's displacement in this frame is d = Fᵀ (P − 𝒫):
// X = d·t_u, Y = d·t_v, Z = d·n (world units), so P = 𝒫 + F d. The frame is
// defined by the parameterization alone, so the same map transfers to any
// other parameterized surface.
//
// Orientation. Before sampling, the UV map is rotated about the anchor so
// that t_u at the anchor points along the tangent-plane projection of a world
// reference direction (default +x; when that projection is shorter than 0.1
// of the reference, +y, then +z, is used instead). apply_displacement_map
// rotates the base region's UV the same way (then by `rotate_deg`), so a map
// exported from a patch on a plane and applied onto a parallel plane keeps
// its world orientation.
//
// Image layout. width × height texels, row-major (index row·width + col),
// square texels of side texel_size() in UV units. Row 0 is the TOP of the
// image, i.e. v = uv_max.y (as an image viewer shows a UV map with v up);
// column 0 is u = uv_min.x. Texel (col, row) has its centre at
//   u = uv_min.x + (col + ½)·texel,  v = uv_max.y − (row + ½)·texel.
// Sampling is bilinear between texel centres (clamped at the image edge);
// a point outside [uv_min, uv_max] is outside the map.
//
// Units. UV coordinates are in the map's UV units; one UV unit is
// uv_to_world world units (1 for an ARAP parameterization in world units).
// Displacements X, Y, Z, height are in world units.
//
// Channels (float32 each): X, Y, Z (tangent-frame vector displacement),
// height (the signed normal component, = Z; for consumers of scalar height
// maps), mask (coverage × feature mask, in [0, 1]: the per-vertex mask
// interpolated over the footprint, 0 outside the footprint; padding texels
// carry copied displacements but mask 0).
#include <cstdint>
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "libblend/pipeline/parameterize.h"

namespace blend {

/// Value of DisplacementMap::frame for maps made by libblend.
inline constexpr const char* kDisplacementFrame =
    "tangent-uv: X = t_u (unit dx/du projected on the tangent plane), Y = n x t_u, Z = n "
    "(unit angle-weighted vertex normal); right-handed; world units";

/// A displacement map: image channels plus the metadata needed to apply it.
struct DisplacementMap {
  int width = 0;   ///< texels per row (along u)
  int height = 0;  ///< rows (along v; row 0 = v max)
  /// Channels, width·height values each, row-major, row 0 = v max.
  std::vector<float> dx, dy, dz, height_channel, mask;
  /// UV rectangle covered by the image (outer texel edges), in UV units.
  Eigen::Vector2d uv_min = Eigen::Vector2d::Zero();
  Eigen::Vector2d uv_max = Eigen::Vector2d::Zero();
  /// UV point placed onto the chosen base vertex by apply_displacement_map
  /// (the anchor vertex of the patch).
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  /// World length of one UV unit (> 0).
  double uv_to_world = 1.0;
  std::string frame = kDisplacementFrame;  ///< frame convention (see header)
  std::string source;    ///< where the detail came from (free text)
  std::string software;  ///< program and version that wrote the map (free text)

  /// Side of a (square) texel in UV units: (uv_max.x − uv_min.x)/width.
  double texel_size() const;
  std::size_t texels() const { return std::size_t(width) * std::size_t(height); }
  /// Checks sizes, finiteness, uv_max > uv_min with square texels (relative
  /// 1e-6), uv_to_world > 0, mask in [0, 1]. Throws InvalidInput naming the
  /// problem, prefixed by `what`.
  void check(const std::string& what = "displacement map") const;
};

/// The five channels at one UV point.
struct DisplacementSample {
  Eigen::Vector3d d = Eigen::Vector3d::Zero();  ///< (X, Y, Z)
  double height = 0.0;
  double mask = 0.0;
  bool inside = false;  ///< the point lies in [uv_min, uv_max]
};

/// Bilinear sample at UV point `uv` (map UV units); see the header for the
/// layout. Outside the rectangle: all zero, inside = false.
DisplacementSample sample_displacement_map(const DisplacementMap& map, const Eigen::Vector2d& uv);

// ---------------------------------------------------------------------------
// Export
// ---------------------------------------------------------------------------

inline constexpr int kAutoTexelsPerEdge = 8;
inline constexpr int kAutoMinResolution = 256;
inline constexpr int kAutoMaxResolution = 4096;

struct MakeMapOptions {
  /// Texels along the longer side of the UV bounding box, in [2, 8192];
  /// 0 (default): automatic, kAutoTexelsPerEdge texels per mean UV edge
  /// length of the patch, at least kAutoMinResolution and at most
  /// kAutoMaxResolution. Bilinear sampling cuts a sharp apex by about its
  /// slope times half a texel, so a texel must be well below the patch's
  /// edge length for the map to keep a feature's peak.
  int resolution = 0;
  /// Extra texels on every side; they receive displacements copied from the
  /// nearest covered texels (so bilinear sampling at the footprint's edge
  /// sees no false zeros) but mask 0. In [0, 64].
  int padding = 2;
  /// Patch vertex placed onto the base vertex when applying; −1: the vertex
  /// closest (in UV) to the centroid of the masked vertices (of all
  /// vertices when the mask is empty or all zero).
  int anchor = -1;
  /// World direction the map's +u axis is aligned with at the anchor (see
  /// the header); the zero vector keeps the UV map's own orientation.
  Eigen::Vector3d reference = Eigen::Vector3d::UnitX();
  /// World length of one UV unit; 0: measured as sqrt(area(𝒫)/area(UV))
  /// (≈ 1 for an ARAP map in world units). Finite, ≥ 0.
  double uv_to_world = 0.0;
  std::string source;    ///< copied to DisplacementMap::source
  std::string software;  ///< copied to DisplacementMap::software
};

struct MakeMapResult {
  DisplacementMap map;
  int anchor = -1;             ///< the anchor vertex used
  int resolution = 0;          ///< texels along the longer side (the automatic choice resolved)
  int covered_texels = 0;      ///< texels whose centre lies in a UV triangle
  int masked_texels = 0;       ///< texels with mask > 0
  double max_displacement = 0; ///< max ‖P_i − 𝒫_i‖ over the vertices
  double rotation_deg = 0.0;   ///< rotation applied to the UV map (reference alignment)
  MatX3 frame_displacement;    ///< d_i = F_iᵀ (P_i − 𝒫_i), n×3, per vertex
  double seconds = 0.0;
};

/// Samples the detail layer of `patch` (P) over its thin-plate (𝒫, same
/// connectivity) with the UV map `uv` of 𝒫 (n×2, e.g. parameterize(𝒫).uv).
/// Each UV triangle is rasterized at the texel centres and the per-vertex
/// d_i = F_iᵀ(P_i − 𝒫_i) and mask values are interpolated barycentrically.
/// `mask`: one 0/1 value per vertex (e.g. the segmentation's is_feature);
/// empty: 1 everywhere (the whole footprint).
/// Throws InvalidInput: vertex/face counts or connectivity differ, uv or mask
/// of the wrong size, non-finite data, a UV triangle with non-positive signed
/// area, invalid options, an anchor out of range.
MakeMapResult make_displacement_map(const Mesh& patch, const Mesh& thin_plate,
                                    const Eigen::Ref<const solvers::MatX2>& uv,
                                    const std::vector<std::uint8_t>& mask,
                                    const MakeMapOptions& options = {});

/// Same, parameterizing the thin-plate first (parameterize.h, ARAP in world
/// units). Also throws what parameterize throws.
MakeMapResult make_displacement_map(const Mesh& patch, const Mesh& thin_plate,
                                    const std::vector<std::uint8_t>& mask,
                                    const MakeMapOptions& options = {},
                                    const ParameterizeOptions& parameterization = {});

// ---------------------------------------------------------------------------
// Apply
// ---------------------------------------------------------------------------

enum class DisplacementMode {
  Vector,  ///< P' = B + s·(X t_u + Y t_v + Z n)
  Height,  ///< P' = B + s·height·n (scalar height map)
};

struct ApplyMapOptions {
  /// Base vertex the map's origin is placed on (required, in range).
  int at_vertex = -1;
  /// Extra rotation of the map about the normal, counter-clockwise seen from
  /// the normal side, in degrees (finite).
  double rotate_deg = 0.0;
  /// Uniform scale of the map (footprint and displacements), finite, > 0.
  double scale = 1.0;
  /// Extra factor on the displacements only (finite).
  double height_scale = 1.0;
  DisplacementMode mode = DisplacementMode::Vector;
  /// A vertex is displaced when the bilinear mask at its UV exceeds this,
  /// in [0, 1).
  double mask_threshold = 0.0;
  /// World direction of the map's +u axis at at_vertex (see the header).
  Eigen::Vector3d reference = Eigen::Vector3d::UnitX();
  /// The base region is the geodesic ball of radius margin·r + 2·h̄ around
  /// at_vertex, r the world distance from the origin to the farthest masked
  /// texel corner (h̄ the base's mean edge length); ≥ 1.
  double region_margin = 1.5;
  /// Parameterization of the base region.
  ParameterizeOptions parameterization{};
  /// Refine the base under the map first: the edges of the region faces
  /// that overlap a masked texel are split at their midpoints, longest
  /// first, until none is longer than this (world units; refine_edge_for()
  /// gives a few texels). 0: no refinement, ≥ 0. New vertices lie on the
  /// base's triangles, their UV and frame interpolated linearly along the
  /// split edge, so the detail is sampled where the map has it instead of
  /// only at the base's own vertices.
  double refine_edge = 0.0;
  /// Adaptive refinement: a face under the map is refined (its edges longer
  /// than refine_edge split) only where the map's displacement at one of its
  /// edge midpoints or its centroid differs from the linear interpolation of
  /// its corners' by more than this fraction of the map's largest
  /// displacement (of the channel the mode uses), or where one of its edges
  /// is longer than 8 × refine_edge (too long to judge by a few samples).
  /// 0 refines every face under the map; in [0, 1).
  double refine_tolerance = 0.002;
  /// Most vertices refinement may add (≥ 0); the estimate is checked before
  /// any work and the count while splitting.
  int max_added_vertices = 4'000'000;
};

/// A refine edge of `texels` texels of `map` in world units, at `scale`.
/// InvalidInput for a non-positive or non-finite texels or scale.
double refine_edge_for(const DisplacementMap& map, double scale = 1.0, double texels = 2.0);

struct ApplyMapDiagnostics {
  int region_vertices = 0;
  int region_faces = 0;
  int displaced_vertices = 0;
  int vertices_added = 0;         ///< by refinement
  int faces_added = 0;            ///< by refinement
  /// Deviation of the result from the map's own surface: at every covered
  /// masked texel centre q, the point the map describes (the base point
  /// under q plus the sampled displacement in the interpolated frame) and
  /// its distance to the result's surface. max is the one-sided Hausdorff
  /// distance map → result over those samples; `relative` divides by the
  /// largest displacement the map holds (its detail height).
  double deviation_max = 0.0;
  double deviation_rms = 0.0;
  double deviation_max_relative = 0.0;
  double map_height = 0.0;        ///< largest ‖displacement‖ over the covered masked texels, world units
  /// Masked texels (mask > mask_threshold) whose centre has no base-region
  /// triangle: the region did not cover the whole feature (base boundary,
  /// or a region too distorted to flatten).
  int uncovered_texels = 0;
  int masked_texels = 0;
  double region_radius = 0.0;     ///< geodesic radius used (world units)
  double max_displacement = 0.0;  ///< max ‖P'_i − B_i‖
  double rotation_deg = 0.0;      ///< reference alignment + rotate_deg
  solvers::ArapParamReport parameterization;
  solvers::UvDistortion distortion;
  double seconds_region = 0.0;
  double seconds_parameterize = 0.0;
  double seconds_sample = 0.0;
  double seconds_total = 0.0;
};

struct ApplyMapResult {
  /// The displaced base: its connectivity, plus the refined vertices and
  /// faces after the base's own (base vertices keep their indices).
  Mesh mesh;
  std::vector<int> displaced;   ///< vertices moved, ascending
  std::vector<std::string> warnings;
  ApplyMapDiagnostics diagnostics;
};

/// Applies `map` to the region of `base` around options.at_vertex: extract
/// the region (region.h), parameterize it (ARAP, near-isometric so world
/// units carry over), rotate its UV (reference + rotate_deg), place the
/// map's origin on at_vertex, bilinear-sample the map at every region
/// vertex and displace it along the base's frame [t_u t_v n]. Vertices
/// outside the map or with mask ≤ mask_threshold keep their position.
/// Throws InvalidInput (invalid map or options, at_vertex out of range,
/// invalid base), TopologyError (non-manifold base, region not a disk) and
/// what parameterize throws. Uncovered masked texels are a warning.
ApplyMapResult apply_displacement_map(const Mesh& base, const DisplacementMap& map,
                                      const ApplyMapOptions& options);

/// The orthonormal tangent-uv frames (see the header) of a mesh with UV map
/// `uv` (n×2): rows i of t_u, t_v, n. For tests and inspection.
struct TangentFrames {
  MatX3 tu, tv, n;
};
TangentFrames tangent_frames(const Mesh& mesh, const Eigen::Ref<const solvers::MatX2>& uv);

}  // namespace blend
