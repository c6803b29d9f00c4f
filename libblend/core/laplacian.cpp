#include "libblend/core/laplacian.h"

#include "solvers/common/cotan.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

namespace blend {

namespace {

// Corner data of one triangle: vertex ids, edge vectors, doubled area.
struct Corner {
  int v[3];
  Eigen::Vector3d p[3];
};

template <typename Fn>
void for_each_triangle(const Mesh& mesh, Fn&& fn) {
  const auto X = points(mesh);
  for (auto f : mesh.faces()) {
    Corner c;
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      if (k < 3) {
        c.v[k] = v.idx();
        c.p[k] = X.row(v.idx()).transpose();
      }
      ++k;
    }
    if (k == 3) fn(f.idx(), c);
  }
}

}  // namespace

// The operators themselves live in the mesh-agnostic solver layer
// (solvers/common/cotan.h); these overloads pass the mesh's arrays.

SparseMatrix cotan_laplacian(const Mesh& mesh, const LaplacianOptions& options) {
  return solvers::cotan_laplacian(points(mesh), faces(mesh),
                                  {.max_cot = options.max_cot,
                                   .degenerate_area_ratio = options.degenerate_area_ratio});
}

Eigen::VectorXd mass_diagonal(const Mesh& mesh, MassType type) {
  return solvers::mass_diagonal(points(mesh), faces(mesh),
                                type == MassType::Barycentric ? solvers::MassKind::Barycentric
                                                              : solvers::MassKind::Voronoi);
}

SparseMatrix mass_matrix(const Mesh& mesh, MassType type) {
  const Eigen::VectorXd m = mass_diagonal(mesh, type);
  SparseMatrix M(m.size(), m.size());
  M.reserve(Eigen::VectorXi::Constant(m.size(), 1));
  for (Eigen::Index i = 0; i < m.size(); ++i) M.insert(i, i) = m[i];
  M.makeCompressed();
  return M;
}

SparseMatrix gradient(const Mesh& mesh) {
  const auto m = static_cast<Eigen::Index>(mesh.n_faces());
  std::vector<Triplet> trip;
  trip.reserve(mesh.n_faces() * 9);
  for_each_triangle(mesh, [&](int f, const Corner& c) {
    const Eigen::Vector3d n = (c.p[1] - c.p[0]).cross(c.p[2] - c.p[0]);
    const double dbl = n.norm();
    if (!(dbl > 0)) return;
    const Eigen::Vector3d u = n / dbl;
    // ∇φ_k = (u × e_k) / (2A), e_k the edge opposite corner k, oriented CCW.
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e = c.p[(k + 2) % 3] - c.p[(k + 1) % 3];
      const Eigen::Vector3d g = u.cross(e) / dbl;
      for (int d = 0; d < 3; ++d) trip.emplace_back(3 * f + d, c.v[k], g[d]);
    }
  });
  SparseMatrix G(3 * m, static_cast<Eigen::Index>(mesh.n_vertices()));
  G.setFromTriplets(trip.begin(), trip.end());
  return G;
}

SparseMatrix divergence(const Mesh& mesh) {
  const Eigen::VectorXd A = [&] {
    Eigen::VectorXd a(mesh.n_faces());
    for_each_triangle(mesh, [&](int f, const Corner& c) {
      a[f] = 0.5 * (c.p[1] - c.p[0]).cross(c.p[2] - c.p[0]).norm();
    });
    return a;
  }();
  Eigen::VectorXd T(3 * A.size());
  for (Eigen::Index f = 0; f < A.size(); ++f) T.segment<3>(3 * f).setConstant(A[f]);
  SparseMatrix D = -(gradient(mesh).transpose() * T.asDiagonal());
  return D;
}

}  // namespace blend
