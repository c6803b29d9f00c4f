#include "libblend/core/surface_tree.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <Eigen/Geometry>
#include <vector>

#include "libblend/core/errors.h"
#include "libblend/core/spatial.h"

namespace blend {

namespace {

// Closest-point queries need no exact predicates: a double kernel suffices.
using K = CGAL::Simple_cartesian<double>;
using Point3 = K::Point_3;
using Triangle = K::Triangle_3;
using TriangleIterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, TriangleIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

}  // namespace

struct SurfaceTree::Impl {
  std::vector<Triangle> triangles;  // corners in the face's vertex order
  std::vector<int> face;            // triangle → mesh face
  Tree tree;

  Impl(const Mesh& m, const Eigen::Vector3d* lo, const Eigen::Vector3d* hi) {
    const MatX3i F = faces(m);
    const auto X = points(m);
    if (!X.allFinite()) throw InvalidInput("surface tree: non-finite vertex coordinates");
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      Point3 p[3];
      Eigen::AlignedBox3d box;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d x = X.row(F(f, k)).transpose();
        p[k] = Point3(x.x(), x.y(), x.z());
        box.extend(x);
      }
      if (lo && !box.intersects(Eigen::AlignedBox3d(*lo, *hi))) continue;
      const Triangle t(p[0], p[1], p[2]);
      if (t.is_degenerate()) continue;
      triangles.push_back(t);
      face.push_back(static_cast<int>(f));
    }
    if (triangles.empty())
      throw InvalidInput(std::string("surface tree: no non-degenerate face") +
                         (lo ? " near the query region" : ""));
    tree.insert(triangles.begin(), triangles.end());
    tree.accelerate_distance_queries();
  }
};

SurfaceTree::SurfaceTree(const Mesh& mesh) : impl_(std::make_unique<Impl>(mesh, nullptr, nullptr)) {}
SurfaceTree::SurfaceTree(const Mesh& mesh, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi)
    : impl_(std::make_unique<Impl>(mesh, &lo, &hi)) {}
SurfaceTree::~SurfaceTree() = default;
SurfaceTree::SurfaceTree(SurfaceTree&&) noexcept = default;
SurfaceTree& SurfaceTree::operator=(SurfaceTree&&) noexcept = default;

SurfaceTree::Hit SurfaceTree::closest(const Eigen::Vector3d& q) const {
  const auto [p, it] = impl_->tree.closest_point_and_primitive(Point3(q.x(), q.y(), q.z()));
  const auto t = static_cast<size_t>(it - impl_->triangles.cbegin());
  const Triangle& tri = impl_->triangles[t];
  auto corner = [&](int k) {
    const Point3& c = tri.vertex(k);
    return Eigen::Vector3d(c.x(), c.y(), c.z());
  };
  // The weights from the closest point of that triangle (the same point,
  // in the face's own vertex order).
  const auto tp = closest_point_on_triangle(q, corner(0), corner(1), corner(2));
  (void)p;
  return {impl_->face[t], tp.bary, tp.point, (tp.point - q).squaredNorm()};
}

double SurfaceTree::squared_distance(const Eigen::Vector3d& q) const {
  return impl_->tree.squared_distance(Point3(q.x(), q.y(), q.z()));
}

}  // namespace blend
