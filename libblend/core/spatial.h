#pragma once
// Spatial queries: a 3-D k-d tree over points (nanoflann, Debian's
// libnanoflann-dev), the closest point of a triangle, and a 2-D uniform-grid
// locator for triangles.
#include <memory>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

/// k-d tree over the rows of an n×3 matrix. The matrix is copied, so the tree
/// stays valid when the source changes.
class PointTree {
 public:
  explicit PointTree(const Eigen::Ref<const MatX3>& points);
  ~PointTree();
  PointTree(PointTree&&) noexcept;
  PointTree& operator=(PointTree&&) noexcept;

  struct Hit {
    int index = -1;
    double squared_distance = 0.0;
  };
  /// Nearest point to q (index −1 when the tree is empty).
  Hit nearest(const Eigen::Vector3d& q) const;
  /// The k nearest points, closest first (fewer when the tree is smaller).
  std::vector<Hit> nearest(const Eigen::Vector3d& q, int k) const;
  Eigen::Index size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The point of a 3-D triangle closest to a query point.
struct TrianglePoint {
  Eigen::Vector3d point;  ///< the closest point of the triangle
  Eigen::Vector3d bary;   ///< its barycentric weights for (a, b, c): each >= 0, sum 1
};

/// Closest point to p on the triangle (a, b, c), by the Voronoi regions of
/// its vertices, edges and face (Ericson, Real-Time Collision Detection,
/// §5.1.5). A vertex region gives that vertex exactly, an edge region a
/// point of that edge (weight 0 for the opposite vertex). A degenerate
/// (zero-area) triangle whose face region is reached gives vertex a.
TrianglePoint closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// Barycentric coordinates of q in the 2-D triangle (a, b, c) (they sum to
/// 1; negative outside); all NaN for a degenerate triangle.
Eigen::Vector3d barycentric_2d(const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                               const Eigen::Vector2d& b, const Eigen::Vector2d& c);

/// 2-D point location in a triangulation (uniform grid of triangle bins).
class TriangleLocator2 {
 public:
  using MatX2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
  /// uv: r×2 vertex positions, F: m×3 triangles. ~2 triangles per cell.
  TriangleLocator2(const Eigen::Ref<const MatX2>& uv, const Eigen::Ref<const MatX3i>& F);

  struct Location {
    int face = -1;                                       ///< −1: not found
    Eigen::Vector3d bary = Eigen::Vector3d::Zero();      ///< weights of F(face, 0..2)
    double distance = 0.0;  ///< 0 inside; else distance to the face (within tolerance)
  };
  /// The triangle containing q. A point outside every triangle but within
  /// `tolerance` of one (boundary round-off) snaps to the closest such
  /// triangle with clamped barycentric weights; otherwise face = −1.
  Location locate(const Eigen::Vector2d& q, double tolerance) const;

 private:
  MatX2 uv_;
  MatX3i F_;
  Eigen::Vector2d lo_, cell_;
  int nx_ = 1, ny_ = 1;
  std::vector<int> start_, items_;  // CSR bins
  void cell_range(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int& i0, int& i1, int& j0,
                  int& j1) const;
};

}  // namespace blend
