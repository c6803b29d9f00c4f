#include "libblend/core/mesh.h"

#include <string>

#include "libblend/core/errors.h"

namespace blend {

PointsMap points(Mesh& mesh) {
  const auto n = static_cast<Eigen::Index>(mesh.n_vertices());
  double* data = n > 0 ? mesh.point(VH(0)).data() : nullptr;
  return PointsMap(data, n, 3);
}

ConstPointsMap points(const Mesh& mesh) {
  const auto n = static_cast<Eigen::Index>(mesh.n_vertices());
  const double* data = n > 0 ? mesh.point(VH(0)).data() : nullptr;
  return ConstPointsMap(data, n, 3);
}

MatX3i faces(const Mesh& mesh) {
  MatX3i F(static_cast<Eigen::Index>(mesh.n_faces()), 3);
  for (auto f : mesh.faces()) {
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      if (k == 3) {
        throw InvalidInput("face " + std::to_string(f.idx()) + " is not a triangle");
      }
      F(f.idx(), k++) = v.idx();
    }
    if (k != 3) {
      throw InvalidInput("face " + std::to_string(f.idx()) + " has " + std::to_string(k) +
                         " vertices");
    }
  }
  return F;
}

Mesh make_mesh(const Eigen::Ref<const MatX3>& V, const Eigen::Ref<const MatX3i>& F) {
  Mesh mesh;
  mesh.reserve(static_cast<size_t>(V.rows()), static_cast<size_t>(V.rows() + F.rows()),
               static_cast<size_t>(F.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    mesh.add_vertex(Mesh::Point(V(i, 0), V(i, 1), V(i, 2)));
  }
  const auto n = static_cast<int>(V.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    if (a < 0 || b < 0 || c < 0 || a >= n || b >= n || c >= n) {
      throw InvalidInput("triangle " + std::to_string(f) + " has a vertex index out of range [0, " +
                         std::to_string(n) + ")");
    }
    if (a == b || b == c || a == c) {
      throw InvalidInput("triangle " + std::to_string(f) + " repeats a vertex");
    }
    if (!mesh.add_face(VH(a), VH(b), VH(c)).is_valid()) {
      throw TopologyError("triangle " + std::to_string(f) + " (" + std::to_string(a) + ", " +
                          std::to_string(b) + ", " + std::to_string(c) +
                          ") creates a non-manifold edge or vertex");
    }
  }
  return mesh;
}

Mesh with_points(const Mesh& mesh, const Eigen::Ref<const MatX3>& V) {
  if (V.rows() != static_cast<Eigen::Index>(mesh.n_vertices())) {
    throw InvalidInput("with_points: " + std::to_string(V.rows()) + " positions for " +
                       std::to_string(mesh.n_vertices()) + " vertices");
  }
  Mesh out = mesh;
  points(out) = V;
  return out;
}

}  // namespace blend
