#pragma once
// The base region (paper §3.2, figure 10; DESIGN.md stage 4): the part of the
// base the thin-plate will be fitted onto, made a topological disk.
#include <string>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

enum class RegionMethod {
  Rings,     ///< seed-and-grow: the seeds' k-ring (the paper's default)
  Geodesic,  ///< base vertices within a geodesic radius of the seeds (paper's alternative)
};

struct RegionOptions {
  RegionMethod method = RegionMethod::Geodesic;
  /// Rings: ring count around the seeds.
  int rings = 10;
  /// Geodesic: radius (absolute, in base units). The fit stage sets it to
  /// (1 + margin) × the thin-plate's geodesic extent from its references.
  double radius = 0.0;
  /// Geodesic: optional per-seed radii (same length as the seeds); a vertex
  /// is selected when dist(seed, v) ≤ seed_radius[seed] for some seed. The
  /// fit stage uses it to cover each thin-plate vertex by the ball of its
  /// nearest reference only, which keeps the region close to the footprint.
  std::vector<double> seed_radius;
};

struct Region {
  Mesh mesh;                     ///< the disk, with its own vertex/face numbering
  std::vector<int> base_vertex;  ///< region vertex → base vertex
  std::vector<int> base_face;    ///< region face → base face
  int holes_filled = 0;          ///< enclosed holes added to make it a disk
  int bowties_fixed = 0;         ///< non-manifold vertices resolved by adding their faces
  /// Distance of each region vertex from the seeds: rings (Rings) or
  /// geodesic edge-path length (Geodesic).
  std::vector<double> seed_distance;
  /// True when the region contains base boundary edges (open base).
  bool touches_base_boundary = false;
  /// Seeds left out because the selection fell apart into several pieces
  /// and only the piece holding the most seeds was kept (grow the region to
  /// join them).
  int seeds_excluded = 0;
};

/// Extracts the region around `seeds` (base vertex indices). Steps: select
/// vertices (rings or geodesic radius), take the faces whose three vertices
/// are selected, keep the edge-connected part holding the most seeds, fill
/// enclosed holes (complement parts that touch neither the base boundary nor
/// are the outer part, i.e. the largest remaining one on a closed base),
/// resolve bow-tie vertices by adding their faces, and check the result is
/// a disk (one boundary loop, Euler characteristic 1).
/// Throws InvalidInput for empty/out-of-range seeds or a non-positive
/// radius, TopologyError when no face is selected, the region would cover a
/// whole closed base, has a handle (genus > 0: "the region has a handle"),
/// or several boundary loops remain.
Region extract_region(const Mesh& base, const std::vector<int>& seeds,
                      const RegionOptions& options = {});

/// Multi-source Dijkstra over mesh edges (Euclidean edge lengths). Vertices
/// farther than max_distance (if > 0) are left at +∞. `start`, when given
/// (one value per source), is each source's initial distance (a negative
/// start −r makes "distance ≤ 0" mean "within r of that source").
/// `nearest`, when given, receives each vertex's closest source (index into
/// `sources`, −1 when unreached).
std::vector<double> edge_geodesic_distance(const Mesh& mesh, const std::vector<int>& sources,
                                           double max_distance = 0.0,
                                           const std::vector<double>* start = nullptr,
                                           std::vector<int>* nearest = nullptr);

}  // namespace blend
