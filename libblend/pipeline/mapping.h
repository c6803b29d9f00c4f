#pragma once
// Barycentric mapping (paper §3.2 eqs. 14–16; DESIGN.md stage 7): each aligned
// thin-plate UV vertex is located in a triangle of the base region's UV map,
// and lifted to 3-D with the same barycentric weights: 𝒫′ = W·B.
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

using MatX2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

struct MapOptions {
  /// Points outside every triangle but within tolerance × the region UV's
  /// bounding-box diagonal snap onto the nearest triangle (round-off at the
  /// region boundary).
  double tolerance = 1e-9;
};

struct MapResult {
  MatX3 positions;               ///< n×3 lifted positions (rows of outside vertices are NaN)
  std::vector<int> face;         ///< region face per vertex, −1 when outside
  MatX3 bary;                    ///< n×3 weights of the face's vertices (F row order)
  std::vector<int> outside;      ///< patch vertices that fell outside the region
  bool complete() const { return outside.empty(); }
};

/// Locates `uv` (n×2, aligned thin-plate UV) in the triangulation
/// (region_uv r×2, F m×3) and lifts onto region_xyz (r×3). Uses a uniform
/// grid of triangle bins (expected O(1) per query). Never throws for points
/// outside: they are listed in MapResult::outside (see require_complete).
/// Throws InvalidInput on size mismatches or non-finite input.
MapResult map_barycentric(const Eigen::Ref<const MatX2>& uv, const Eigen::Ref<const MatX2>& region_uv,
                          const Eigen::Ref<const MatX3i>& F, const Eigen::Ref<const MatX3>& region_xyz,
                          const MapOptions& options = {});

/// Throws InvalidInput "N thin-plate vertices fall outside the base region
/// (e.g. vertex i); grow the region" unless result.complete().
void require_complete(const MapResult& result);

}  // namespace blend
