#include "libblend/laplacian.h"

#include <algorithm>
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

SparseMatrix cotan_laplacian(const Mesh& mesh, const LaplacianOptions& options) {
  // Pass 1: per-halfedge cotangent of the angle opposite the halfedge in its
  // face (0 for boundary halfedges and degenerate faces).
  const auto X = points(mesh);
  std::vector<double> cot(mesh.n_halfedges(), 0.0);
  for (auto f : mesh.faces()) {
    HH h[3];
    h[0] = mesh.halfedge_handle(f);
    h[1] = mesh.next_halfedge_handle(h[0]);
    h[2] = mesh.next_halfedge_handle(h[1]);
    Eigen::Vector3d p[3];  // p[k] = the vertex opposite halfedge h[k]
    for (int k = 0; k < 3; ++k)
      p[k] = X.row(mesh.to_vertex_handle(h[(k + 1) % 3]).idx()).transpose();
    double longest = 0.0;
    for (int k = 0; k < 3; ++k)
      longest = std::max(longest, (p[(k + 1) % 3] - p[k]).squaredNorm());
    const double dbl_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (!(0.5 * dbl_area > options.degenerate_area_ratio * longest)) continue;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e1 = p[(k + 1) % 3] - p[k];
      const Eigen::Vector3d e2 = p[(k + 2) % 3] - p[k];
      cot[h[k].idx()] = std::clamp(e1.dot(e2) / dbl_area, -options.max_cot, options.max_cot);
    }
  }
  // Pass 2: assemble column by column (L is symmetric) straight into
  // compressed storage; each column's entries are its vertex's one-ring,
  // sorted by row.
  const auto n = static_cast<Eigen::Index>(mesh.n_vertices());
  SparseMatrix L(n, n);
  Eigen::VectorXi column_sizes(n);
  for (auto v : mesh.vertices()) column_sizes[v.idx()] = 1 + static_cast<int>(mesh.valence(v));
  L.reserve(column_sizes);
  std::vector<std::pair<int, double>> col;
  for (auto v : mesh.vertices()) {
    col.clear();
    double diag = 0.0;
    for (auto h : mesh.voh_range(v)) {
      const double w = 0.5 * (cot[h.idx()] + cot[mesh.opposite_halfedge_handle(h).idx()]);
      col.emplace_back(mesh.to_vertex_handle(h).idx(), w);
      diag -= w;
    }
    col.emplace_back(v.idx(), diag);
    std::sort(col.begin(), col.end());
    for (const auto& [row, w] : col) L.insert(row, v.idx()) = w;
  }
  L.makeCompressed();
  return L;
}

Eigen::VectorXd mass_diagonal(const Mesh& mesh, MassType type) {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(mesh.n_vertices()));
  for_each_triangle(mesh, [&](int, const Corner& c) {
    const double area = 0.5 * (c.p[1] - c.p[0]).cross(c.p[2] - c.p[0]).norm();
    if (type == MassType::Barycentric || !(area > 0)) {
      for (int k = 0; k < 3; ++k) m[c.v[k]] += area / 3.0;
      return;
    }
    double dots[3];
    for (int k = 0; k < 3; ++k)
      dots[k] = (c.p[(k + 1) % 3] - c.p[k]).dot(c.p[(k + 2) % 3] - c.p[k]);
    const int obtuse = dots[0] < 0 ? 0 : dots[1] < 0 ? 1 : dots[2] < 0 ? 2 : -1;
    if (obtuse >= 0) {
      for (int k = 0; k < 3; ++k) m[c.v[k]] += (k == obtuse ? 0.5 : 0.25) * area;
      return;
    }
    // Voronoi area of corner k: ⅛ (|e_k,k+1|² cot(angle at k+2) + |e_k,k+2|² cot(angle at k+1)).
    const double dbl = 2.0 * area;
    for (int k = 0; k < 3; ++k) {
      const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      const double cot1 = dots[k1] / dbl, cot2 = dots[k2] / dbl;
      m[c.v[k]] += 0.125 * ((c.p[k1] - c.p[k]).squaredNorm() * cot2 +
                            (c.p[k2] - c.p[k]).squaredNorm() * cot1);
    }
  });
  return m;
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
