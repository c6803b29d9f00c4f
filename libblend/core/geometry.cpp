#include "libblend/core/geometry.h"

#include <cmath>
#include <Eigen/Geometry>
#include <string>

#include "libblend/core/errors.h"

namespace blend {

namespace {

struct Tri {
  Eigen::Vector3d a, b, c;
  int ia, ib, ic;
};

template <typename Points>
Tri triangle_of(const Mesh& mesh, const Points& X, FH f) {
  auto h = mesh.halfedge_handle(f);
  Tri t;
  t.ia = mesh.to_vertex_handle(h).idx();
  h = mesh.next_halfedge_handle(h);
  t.ib = mesh.to_vertex_handle(h).idx();
  h = mesh.next_halfedge_handle(h);
  t.ic = mesh.to_vertex_handle(h).idx();
  t.a = X.row(t.ia).transpose();
  t.b = X.row(t.ib).transpose();
  t.c = X.row(t.ic).transpose();
  return t;
}

void check_rows(const Mesh& mesh, const Eigen::Ref<const MatX3>& X, const char* what) {
  if (X.rows() != static_cast<Eigen::Index>(mesh.n_vertices()))
    throw InvalidInput(std::string(what) + ": " + std::to_string(X.rows()) +
                       " positions for a mesh of " + std::to_string(mesh.n_vertices()) +
                       " vertices");
}

}  // namespace

Eigen::VectorXd face_areas(const Mesh& mesh) {
  const auto X = points(mesh);
  Eigen::VectorXd A(mesh.n_faces());
  for (auto f : mesh.faces()) {
    const auto t = triangle_of(mesh, X, f);
    A[f.idx()] = 0.5 * (t.b - t.a).cross(t.c - t.a).norm();
  }
  return A;
}

MatX3 face_normals(const Mesh& mesh) { return face_normals(mesh, points(mesh)); }

MatX3 face_normals(const Mesh& mesh, const Eigen::Ref<const MatX3>& X) {
  check_rows(mesh, X, "face_normals");
  MatX3 N(mesh.n_faces(), 3);
  for (auto f : mesh.faces()) {
    const auto t = triangle_of(mesh, X, f);
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a);
    const double len = n.norm();
    N.row(f.idx()) = len > 0 ? Eigen::RowVector3d((n / len).transpose()) : Eigen::RowVector3d::Zero();
  }
  return N;
}

MatX3 vertex_normals(const Mesh& mesh, VertexNormalWeighting weighting) {
  return vertex_normals(mesh, points(mesh), weighting);
}

MatX3 vertex_normals(const Mesh& mesh, const Eigen::Ref<const MatX3>& X,
                     VertexNormalWeighting weighting) {
  check_rows(mesh, X, "vertex_normals");
  MatX3 N = MatX3::Zero(mesh.n_vertices(), 3);
  for (auto f : mesh.faces()) {
    const auto t = triangle_of(mesh, X, f);
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a);
    if (weighting == VertexNormalWeighting::Area) {
      N.row(t.ia) += n.transpose();
      N.row(t.ib) += n.transpose();
      N.row(t.ic) += n.transpose();
      continue;
    }
    const double len = n.norm();
    if (!(len > 0)) continue;
    const Eigen::Vector3d u = n / len;
    auto angle = [](const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& r) {
      const Eigen::Vector3d e1 = q - p, e2 = r - p;
      return std::atan2(e1.cross(e2).norm(), e1.dot(e2));
    };
    N.row(t.ia) += angle(t.a, t.b, t.c) * u.transpose();
    N.row(t.ib) += angle(t.b, t.c, t.a) * u.transpose();
    N.row(t.ic) += angle(t.c, t.a, t.b) * u.transpose();
  }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double len = N.row(i).norm();
    if (len > 0) N.row(i) /= len;
  }
  return N;
}

double mean_edge_length(const Mesh& mesh) {
  if (mesh.n_edges() == 0) return 0.0;
  const auto X = points(mesh);
  double sum = 0.0;
  for (auto e : mesh.edges()) {
    const auto h = mesh.halfedge_handle(e, 0);
    sum += (X.row(mesh.to_vertex_handle(h).idx()) - X.row(mesh.from_vertex_handle(h).idx())).norm();
  }
  return sum / static_cast<double>(mesh.n_edges());
}

double bounding_box_diagonal(const Mesh& mesh) {
  if (mesh.n_vertices() == 0) return 0.0;
  const auto X = points(mesh);
  return (X.colwise().maxCoeff() - X.colwise().minCoeff()).norm();
}

double surface_area(const Mesh& mesh) { return face_areas(mesh).sum(); }

double signed_volume(const Mesh& mesh) {
  const auto X = points(mesh);
  double v = 0.0;
  for (auto f : mesh.faces()) {
    const auto t = triangle_of(mesh, X, f);
    v += t.a.dot(t.b.cross(t.c));
  }
  return v / 6.0;
}

}  // namespace blend
