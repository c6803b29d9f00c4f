#include "solvers/common/cotan.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

namespace blend::solvers {

namespace {

void check_options(const CotanOptions& o) {
  if (!(o.max_cot > 0) || !std::isfinite(o.max_cot)) {
    throw SolverError("cotan: max_cot must be finite and > 0");
  }
  if (!(o.degenerate_area_ratio >= 0) || !std::isfinite(o.degenerate_area_ratio)) {
    throw SolverError("cotan: degenerate_area_ratio must be finite and >= 0");
  }
}

Eigen::Vector3d row(const Eigen::Ref<const RowMatX3>& V, int i) { return V.row(i).transpose(); }

}  // namespace

void validate_triangles(const Eigen::Ref<const RowMatX3>& V, const Eigen::Ref<const RowMatX3i>& F,
                        const char* who) {
  const Eigen::Index n = V.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!V.row(i).allFinite()) {
      std::ostringstream os;
      os << who << ": vertex " << i << " has a non-finite coordinate (" << V(i, 0) << ", "
         << V(i, 1) << ", " << V(i, 2) << ")";
      throw SolverError(os.str());
    }
  }
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (F(f, k) < 0 || F(f, k) >= n) {
        throw SolverError(std::string(who) + ": face " + std::to_string(f) + " has vertex index " +
                          std::to_string(F(f, k)) + " outside [0, " + std::to_string(n) + ")");
      }
    }
    if (F(f, 0) == F(f, 1) || F(f, 1) == F(f, 2) || F(f, 0) == F(f, 2)) {
      throw SolverError(std::string(who) + ": face " + std::to_string(f) +
                        " repeats a vertex (" + std::to_string(F(f, 0)) + ", " +
                        std::to_string(F(f, 1)) + ", " + std::to_string(F(f, 2)) + ")");
    }
  }
}

Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> cotan_half_weights(
    const Eigen::Ref<const RowMatX3>& V, const Eigen::Ref<const RowMatX3i>& F,
    const CotanOptions& options) {
  check_options(options);
  validate_triangles(V, F, "cotan");
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> C(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d p[3] = {row(V, F(f, 0)), row(V, F(f, 1)), row(V, F(f, 2))};
    double longest = 0.0;
    for (int k = 0; k < 3; ++k) longest = std::max(longest, (p[(k + 1) % 3] - p[k]).squaredNorm());
    const double dbl_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (!(0.5 * dbl_area > options.degenerate_area_ratio * longest) || !(dbl_area > 0)) {
      C.row(f).setZero();
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e1 = p[(k + 1) % 3] - p[k];
      const Eigen::Vector3d e2 = p[(k + 2) % 3] - p[k];
      C(f, k) = 0.5 * std::clamp(e1.dot(e2) / dbl_area, -options.max_cot, options.max_cot);
    }
  }
  return C;
}

Eigen::SparseMatrix<double> laplacian_from_half_weights(
    Eigen::Index num_vertices, const Eigen::Ref<const RowMatX3i>& F,
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>& W) {
  if (W.rows() != F.rows()) {
    throw SolverError("cotan: half weights have " + std::to_string(W.rows()) + " rows, F has " +
                      std::to_string(F.rows()));
  }
  const auto n = static_cast<std::size_t>(num_vertices);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) < 0 || F(f, k) >= num_vertices)
        throw SolverError("cotan: face " + std::to_string(f) + " has vertex index " +
                          std::to_string(F(f, k)) + " outside [0, " + std::to_string(n) + ")");
  // Off-diagonal (row, weight) pairs bucketed by column (counting sort),
  // then sorted and merged per column; assembled straight into CSC arrays.
  std::vector<int> start(n + 1, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) start[static_cast<std::size_t>(F(f, k)) + 1] += 2;
  for (std::size_t v = 0; v < n; ++v) start[v + 1] += start[v];
  std::vector<std::pair<int, double>> pairs(static_cast<std::size_t>(start[n]));
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int q = 0; q < 3; ++q) {  // edge opposite corner q joins a and b
      const int a = F(f, (q + 1) % 3), b = F(f, (q + 2) % 3);
      pairs[static_cast<std::size_t>(fill[a]++)] = {b, W(f, q)};
      pairs[static_cast<std::size_t>(fill[b]++)] = {a, W(f, q)};
    }
  }
  std::vector<int> unique(n, 0);
  for (std::size_t v = 0; v < n; ++v) {
    auto first = pairs.begin() + start[v], last = pairs.begin() + start[v + 1];
    std::sort(first, last, [](const auto& x, const auto& y) { return x.first < y.first; });
    auto out = first;
    for (auto it = first; it != last;) {
      *out = *it;
      for (++it; it != last && it->first == out->first; ++it) out->second += it->second;
      ++out;
    }
    unique[v] = static_cast<int>(out - first);
  }
  Eigen::SparseMatrix<double> L(num_vertices, num_vertices);
  std::size_t nnz = 0;
  for (std::size_t v = 0; v < n; ++v) nnz += static_cast<std::size_t>(unique[v]) + (unique[v] ? 1 : 0);
  L.resizeNonZeros(static_cast<Eigen::Index>(nnz));
  int* outer = L.outerIndexPtr();
  int* inner = L.innerIndexPtr();
  double* value = L.valuePtr();
  int pos = 0;
  for (std::size_t v = 0; v < n; ++v) {
    outer[v] = pos;
    if (unique[v] == 0) continue;  // vertex in no face: empty column
    const auto* first = pairs.data() + start[v];
    const auto* last = first + unique[v];
    double diag = 0.0;
    for (const auto* p = first; p != last; ++p) diag -= p->second;
    bool placed = false;
    for (const auto* p = first; p != last; ++p) {
      if (!placed && p->first > static_cast<int>(v)) {
        inner[pos] = static_cast<int>(v);
        value[pos++] = diag;
        placed = true;
      }
      inner[pos] = p->first;
      value[pos++] = p->second;
    }
    if (!placed) {
      inner[pos] = static_cast<int>(v);
      value[pos++] = diag;
    }
  }
  outer[n] = pos;
  return L;
}

Eigen::SparseMatrix<double> cotan_laplacian(const Eigen::Ref<const RowMatX3>& V,
                                            const Eigen::Ref<const RowMatX3i>& F,
                                            const CotanOptions& options) {
  const auto W = cotan_half_weights(V, F, options);
  return laplacian_from_half_weights(V.rows(), F, W);
}

Eigen::VectorXd mass_diagonal(const Eigen::Ref<const RowMatX3>& V,
                              const Eigen::Ref<const RowMatX3i>& F, MassKind kind) {
  validate_triangles(V, F, "cotan");
  Eigen::VectorXd m = Eigen::VectorXd::Zero(V.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int v[3] = {F(f, 0), F(f, 1), F(f, 2)};
    const Eigen::Vector3d p[3] = {row(V, v[0]), row(V, v[1]), row(V, v[2])};
    const double area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (kind == MassKind::Barycentric || !(area > 0)) {
      for (int k = 0; k < 3; ++k) m[v[k]] += area / 3.0;
      continue;
    }
    double dots[3];
    for (int k = 0; k < 3; ++k) dots[k] = (p[(k + 1) % 3] - p[k]).dot(p[(k + 2) % 3] - p[k]);
    const int obtuse = dots[0] < 0 ? 0 : dots[1] < 0 ? 1 : dots[2] < 0 ? 2 : -1;
    if (obtuse >= 0) {
      for (int k = 0; k < 3; ++k) m[v[k]] += (k == obtuse ? 0.5 : 0.25) * area;
      continue;
    }
    // Voronoi area of corner k: ⅛ (|e_k,k+1|² cot(angle at k+2) + |e_k,k+2|² cot(angle at k+1)).
    const double dbl = 2.0 * area;
    for (int k = 0; k < 3; ++k) {
      const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      m[v[k]] += 0.125 * ((p[k1] - p[k]).squaredNorm() * dots[k2] / dbl +
                          (p[k2] - p[k]).squaredNorm() * dots[k1] / dbl);
    }
  }
  return m;
}

Eigen::VectorXi vertex_components(Eigen::Index num_vertices, const Eigen::Ref<const RowMatX3i>& F,
                                  int& count) {
  std::vector<int> parent(static_cast<std::size_t>(num_vertices));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  };
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k);
      if (a < 0 || a >= num_vertices) {
        throw SolverError("cotan: face " + std::to_string(f) + " has vertex index " +
                          std::to_string(a) + " outside [0, " + std::to_string(num_vertices) +
                          ")");
      }
    }
    for (int k = 1; k < 3; ++k) {
      int ra = find(F(f, 0)), rb = find(F(f, k));
      if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);  // root = smallest vertex
    }
  }
  Eigen::VectorXi label(num_vertices);
  count = 0;
  std::vector<int> root_label(static_cast<std::size_t>(num_vertices), -1);
  for (Eigen::Index i = 0; i < num_vertices; ++i) {
    const int r = find(static_cast<int>(i));
    if (root_label[r] < 0) root_label[r] = count++;
    label[i] = root_label[r];
  }
  return label;
}

std::vector<int> breadth_first_order(Eigen::Index n, const Eigen::Ref<const RowMatX3i>& F) {
  std::vector<int> begin(static_cast<std::size_t>(n) + 1, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int q = 0; q < 3; ++q) begin[F(f, q) + 1] += 2;
  for (Eigen::Index i = 0; i < n; ++i) begin[i + 1] += begin[i];
  std::vector<int> adj(static_cast<std::size_t>(begin[n]));
  std::vector<int> fill(begin.begin(), begin.end() - 1);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int q = 0; q < 3; ++q) {
      const int a = F(f, q);
      adj[fill[a]++] = F(f, (q + 1) % 3);
      adj[fill[a]++] = F(f, (q + 2) % 3);
    }
  std::vector<int> order;
  order.reserve(static_cast<std::size_t>(n));
  std::vector<char> seen(static_cast<std::size_t>(n), 0);
  for (Eigen::Index s = 0; s < n; ++s) {
    if (seen[s]) continue;
    seen[s] = 1;
    std::size_t head = order.size();
    order.push_back(static_cast<int>(s));
    for (; head < order.size(); ++head) {
      const int v = order[head];
      for (int p = begin[v]; p < begin[v + 1]; ++p) {
        const int w = adj[p];
        if (!seen[w]) {
          seen[w] = 1;
          order.push_back(w);
        }
      }
    }
  }
  return order;
}


}  // namespace blend::solvers
