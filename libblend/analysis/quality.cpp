// Mesh-quality report and surface distance (see quality.h). CGAL supplies
// the self-intersection test (Polygon_mesh_processing) and the AABB tree of
// the point-to-surface distance.
#include "libblend/analysis/quality.h"

#include <CGAL/AABB_traits.h>
#include <Eigen/Geometry>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "libblend/core/errors.h"
#include "libblend/core/surface_tree.h"
#include "libblend/pipeline/segment.h"
#include "libblend/core/validate.h"

namespace blend {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = K::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point3>;

constexpr double kRadToDeg = 180.0 / M_PI;

double angle_between(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

// Pairs of intersecting faces (CGAL PMP::self_intersections on a
// Surface_mesh of the non-degenerate faces); −1 when CGAL's halfedge
// structure rejects a face.
int count_self_intersections(const Mesh& mesh, const std::vector<char>& degenerate) {
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> vmap;
  vmap.reserve(mesh.n_vertices());
  for (const auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    vmap.push_back(sm.add_vertex(Point3(p[0], p[1], p[2])));
  }
  for (const auto f : mesh.faces()) {
    if (degenerate[static_cast<size_t>(f.idx())]) continue;
    std::array<SurfaceMesh::Vertex_index, 3> t;
    int k = 0;
    for (const auto v : mesh.fv_range(f)) t[static_cast<size_t>(k++)] = vmap[static_cast<size_t>(v.idx())];
    if (sm.add_face(t[0], t[1], t[2]) == SurfaceMesh::null_face()) return -1;
  }
  std::vector<std::pair<SurfaceMesh::Face_index, SurfaceMesh::Face_index>> pairs;
  CGAL::Polygon_mesh_processing::self_intersections(sm, std::back_inserter(pairs));
  return static_cast<int>(pairs.size());
}

}  // namespace

QualityReport mesh_quality(const Mesh& mesh, const QualityOptions& options) {
  if (!(options.degenerate_tolerance >= 0) || !std::isfinite(options.degenerate_tolerance))
    throw InvalidInput("quality: degenerate_tolerance must be a finite number >= 0");
  QualityReport r;
  r.vertices = static_cast<int>(mesh.n_vertices());
  r.faces = static_cast<int>(mesh.n_faces());
  if (!points(mesh).allFinite())
    throw InvalidInput("quality: the mesh has non-finite vertex coordinates");
  const MatX3i F = faces(mesh);  // throws on non-triangles
  const auto X = points(mesh);

  // ---- per-face shape ---------------------------------------------------------
  std::vector<char> degenerate(static_cast<size_t>(r.faces), 0);
  std::vector<Eigen::Vector3d> normal(static_cast<size_t>(r.faces), Eigen::Vector3d::Zero());
  std::vector<double> aspect;
  aspect.reserve(static_cast<size_t>(r.faces));
  double angle_sum = 0.0, min_angle = M_PI;
  int angles = 0, below10 = 0, above150 = 0;
  for (int f = 0; f < r.faces; ++f) {
    const Eigen::Vector3d p[3] = {X.row(F(f, 0)).transpose(), X.row(F(f, 1)).transpose(),
                                  X.row(F(f, 2)).transpose()};
    const Eigen::Vector3d n = (p[1] - p[0]).cross(p[2] - p[0]);
    const double area = 0.5 * n.norm();
    double len[3], longest = 0.0, perimeter = 0.0;
    for (int k = 0; k < 3; ++k) {
      len[k] = (p[(k + 1) % 3] - p[k]).norm();
      longest = std::max(longest, len[k]);
      perimeter += len[k];
    }
    if (!(longest > 0) || area <= options.degenerate_tolerance * longest * longest) {
      degenerate[static_cast<size_t>(f)] = 1;
      ++r.degenerate_faces;
      continue;
    }
    normal[static_cast<size_t>(f)] = n / n.norm();
    double fmin = M_PI, fmax = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double a = angle_between(p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
      fmin = std::min(fmin, a);
      fmax = std::max(fmax, a);
      angle_sum += a;
      ++angles;
    }
    min_angle = std::min(min_angle, fmin);
    below10 += fmin * kRadToDeg < 10.0;
    above150 += fmax * kRadToDeg > 150.0;
    const double inradius = 2.0 * area / perimeter;
    aspect.push_back(longest / (2.0 * std::sqrt(3.0) * inradius));
  }
  const int good = r.faces - r.degenerate_faces;
  if (good > 0) {
    r.min_angle_deg = min_angle * kRadToDeg;
    r.mean_angle_deg = angle_sum / angles * kRadToDeg;
    r.share_below_10deg = static_cast<double>(below10) / good;
    r.share_above_150deg = static_cast<double>(above150) / good;
    r.aspect_p50 = quantile(aspect, 0.5);
    r.aspect_p90 = quantile(aspect, 0.9);
    r.aspect_p99 = quantile(aspect, 0.99);
    r.aspect_max = *std::max_element(aspect.begin(), aspect.end());
  }

  // ---- flipped faces: folded back onto the majority of their neighbours -------
  const double fold_cos = std::cos(150.0 / kRadToDeg);
  for (const auto f : mesh.faces()) {
    if (degenerate[static_cast<size_t>(f.idx())]) continue;
    int neighbours = 0, opposed = 0;
    for (const auto g : mesh.ff_range(f)) {
      if (degenerate[static_cast<size_t>(g.idx())]) continue;
      ++neighbours;
      opposed += normal[static_cast<size_t>(f.idx())].dot(normal[static_cast<size_t>(g.idx())]) < fold_cos;
    }
    r.flipped_faces += neighbours > 0 && 2 * opposed > neighbours;
  }

  // ---- topology (validate's counts) -------------------------------------------
  const ValidationReport v = validate(mesh);
  r.non_manifold_edges = v.non_manifold_edges + v.inconsistent_edges;
  r.non_manifold_vertices = v.non_manifold_vertices;
  r.boundary_loops = v.boundary_loops;
  r.components = v.components;
  r.genus = v.genus;
  r.isolated_vertices = v.isolated_vertices;
  r.euler_characteristic = v.euler_characteristic;

  if (options.self_intersections && r.faces > 0)
    r.self_intersections = count_self_intersections(mesh, degenerate);
  return r;
}

namespace {

using Triangle = K::Triangle_3;
using TriangleIterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, TriangleIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

// The non-degenerate triangles of a mesh (with a box: those with a corner in
// it), checked.
std::vector<Triangle> triangles_of(const Mesh& m, const std::string& name,
                                   const Eigen::Vector3d* lo = nullptr,
                                   const Eigen::Vector3d* hi = nullptr) {
  if (m.n_faces() == 0) throw InvalidInput("surface distance: the " + name + " mesh has no faces");
  if (!points(m).allFinite())
    throw InvalidInput("surface distance: the " + name + " mesh has non-finite vertex coordinates");
  std::vector<Triangle> t;
  const MatX3i F = faces(m);
  const auto X = points(m);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Point3 p[3];
    bool inside = lo == nullptr;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d x = X.row(F(f, k)).transpose();
      p[k] = Point3(x.x(), x.y(), x.z());
      if (!inside) inside = (x.array() >= lo->array()).all() && (x.array() <= hi->array()).all();
    }
    if (!inside) continue;
    const Triangle tri(p[0], p[1], p[2]);
    if (!tri.is_degenerate()) t.push_back(tri);
  }
  if (t.empty())
    throw InvalidInput("surface distance: no non-degenerate face of the " + name + " mesh" +
                       (lo ? " lies near the query region" : ""));
  return t;
}

struct DistanceSum {
  double max = 0.0, sum = 0.0, sum2 = 0.0;
  long n = 0;
  void add(double s) {
    max = std::max(max, s);
    sum += s;
    sum2 += s * s;
    ++n;
  }
  SurfaceDistance result() const {
    SurfaceDistance d;
    d.hausdorff = max;
    d.samples = static_cast<int>(n);
    if (n > 0) {
      d.mean = sum / static_cast<double>(n);
      d.rms = std::sqrt(sum2 / static_cast<double>(n));
    }
    return d;
  }
};

Point3 point_of(const Mesh& m, VH v) {
  const auto& p = m.point(v);
  return Point3(p[0], p[1], p[2]);
}

}  // namespace

// The closest-point queries are SurfaceTree's (libblend/core/surface_tree.h);
// its errors are named after the mesh here.
struct SurfaceLocator::Impl {
  SurfaceTree tree;
  template <typename... Box>
  static SurfaceTree make(const Mesh& mesh, const std::string& name, const Box&... box) {
    if (mesh.n_faces() == 0)
      throw InvalidInput("surface distance: the " + name + " mesh has no faces");
    try {
      return SurfaceTree(mesh, box...);
    } catch (const InvalidInput& e) {
      throw InvalidInput("surface distance: the " + name + " mesh: " + e.what());
    }
  }
};

SurfaceLocator::SurfaceLocator(const Mesh& mesh, const std::string& name)
    : impl_(std::make_unique<Impl>(Impl{Impl::make(mesh, name)})) {}
SurfaceLocator::SurfaceLocator(const Mesh& mesh, const Eigen::Vector3d& lo,
                               const Eigen::Vector3d& hi, const std::string& name)
    : impl_(std::make_unique<Impl>(Impl{Impl::make(mesh, name, lo, hi)})) {}
SurfaceLocator::~SurfaceLocator() = default;
SurfaceLocator::SurfaceLocator(SurfaceLocator&&) noexcept = default;
SurfaceLocator& SurfaceLocator::operator=(SurfaceLocator&&) noexcept = default;

double SurfaceLocator::squared_distance(const Eigen::Vector3d& x) const {
  return impl_->tree.squared_distance(x);
}
double SurfaceLocator::distance(const Eigen::Vector3d& x) const {
  return std::sqrt(squared_distance(x));
}

SurfaceDistance surface_distance(const Mesh& a, const Mesh& b) {
  const std::vector<Triangle> ta = triangles_of(a, "first"), tb = triangles_of(b, "second");
  DistanceSum sum;
  auto one_way = [&](const Mesh& from, const std::vector<Triangle>& to) {
    Tree tree(to.begin(), to.end());
    tree.accelerate_distance_queries();
    for (const auto v : from.vertices())
      if (!from.is_isolated(v)) sum.add(std::sqrt(tree.squared_distance(point_of(from, v))));
  };
  one_way(a, tb);
  one_way(b, ta);
  return sum.result();
}

SurfaceDistance region_distance(const Mesh& mesh, const Mesh& patch) {
  const std::vector<Triangle> tm = triangles_of(mesh, "first"), tp = triangles_of(patch, "second");
  DistanceSum sum;
  {
    Tree tree(tm.begin(), tm.end());
    tree.accelerate_distance_queries();
    for (const auto v : patch.vertices())
      if (!patch.is_isolated(v)) sum.add(std::sqrt(tree.squared_distance(point_of(patch, v))));
  }
  // Boundary edges of the patch, to tell "over the patch" from "beside it".
  std::vector<K::Segment_3> boundary;
  for (const auto e : patch.edges())
    if (patch.is_boundary(e)) {
      const HH h = patch.halfedge_handle(e, 0);
      boundary.emplace_back(point_of(patch, patch.from_vertex_handle(h)),
                            point_of(patch, patch.to_vertex_handle(h)));
    }
  const auto X = points(patch);
  const double eps = 1e-9 * (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm();
  Tree tree(tp.begin(), tp.end());
  tree.accelerate_distance_queries();
  // Area-weighted vertex normals of mesh: a vertex facing away from the
  // patch face it is closest to (the far side of a thin body) is not over it.
  const MatX3i F = faces(mesh);
  const auto Y = points(mesh);
  MatX3 N = MatX3::Zero(Y.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::RowVector3d n =
        (Y.row(F(f, 1)) - Y.row(F(f, 0))).cross(Y.row(F(f, 2)) - Y.row(F(f, 0)));
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n;
  }
  for (const auto v : mesh.vertices()) {
    if (mesh.is_isolated(v)) continue;
    const Point3 q = point_of(mesh, v);
    const auto [c, primitive] = tree.closest_point_and_primitive(q);
    const K::Vector_3 pn = primitive->supporting_plane().orthogonal_vector();
    const Eigen::RowVector3d vn = N.row(v.idx());
    if (pn.x() * vn.x() + pn.y() * vn.y() + pn.z() * vn.z() <= 0) continue;
    bool on_boundary = false;
    for (const auto& seg : boundary)
      if (CGAL::squared_distance(c, seg) <= eps * eps) {
        on_boundary = true;
        break;
      }
    if (!on_boundary) sum.add(std::sqrt(CGAL::squared_distance(q, c)));
  }
  return sum.result();
}

}  // namespace blend
