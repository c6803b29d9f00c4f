#pragma once
// Closest points on a triangle mesh's surface: CGAL's AABB tree over the
// mesh's non-degenerate faces, answering with the face and the barycentric
// weights of the point, so that the answer can seed a Reference or a region.
#include <memory>

#include "libblend/core/mesh.h"

namespace blend {

class SurfaceTree {
 public:
  /// Every non-degenerate face of `mesh`. Throws InvalidInput when the mesh
  /// has no such face or non-finite coordinates.
  explicit SurfaceTree(const Mesh& mesh);
  /// Only the faces whose bounding box meets the box [lo, hi]: exact for
  /// every query whose closest point lies in the box (a query inside it
  /// whose distance is less than its distance to the box's outside).
  SurfaceTree(const Mesh& mesh, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
  ~SurfaceTree();
  SurfaceTree(SurfaceTree&&) noexcept;
  SurfaceTree& operator=(SurfaceTree&&) noexcept;

  struct Hit {
    int face = -1;                                  ///< the mesh's face index
    Eigen::Vector3d bary = Eigen::Vector3d::Zero();  ///< weights of the face's vertices (fv order)
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    double squared_distance = 0.0;
  };
  /// The closest surface point to q.
  Hit closest(const Eigen::Vector3d& q) const;
  /// Squared distance from q to the surface (cheaper: no face lookup).
  double squared_distance(const Eigen::Vector3d& q) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace blend
