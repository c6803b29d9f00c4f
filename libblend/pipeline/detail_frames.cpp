#include "libblend/pipeline/detail_frames.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "solvers/deform/arap.h"

namespace blend {

namespace {

void check_same_size(const Mesh& patch, const Mesh& thin_plate) {
  if (thin_plate.n_vertices() != patch.n_vertices())
    throw InvalidInput("the thin-plate has " + std::to_string(thin_plate.n_vertices()) +
                       " vertices, the patch " + std::to_string(patch.n_vertices()));
}

}  // namespace

std::vector<int> tail_anchors(const Mesh& patch, const Mesh& thin_plate,
                              const std::vector<int>& smooth, double fraction) {
  check_same_size(patch, thin_plate);
  if (!std::isfinite(fraction))
    throw InvalidInput("the tail-anchor fraction must be finite, got " + std::to_string(fraction));
  std::vector<int> anchors;
  if (fraction <= 0.0) return anchors;
  const auto n = static_cast<Eigen::Index>(patch.n_vertices());
  std::vector<std::uint8_t> mask(static_cast<size_t>(n), 1);
  for (int i : smooth) {
    if (i < 0 || i >= n) throw InvalidInput("a smooth vertex is out of range");
    mask[static_cast<size_t>(i)] = 0;
  }
  const MatX3 P = points(patch), T = points(thin_plate);
  const MatX3 N = vertex_normals(thin_plate);
  std::vector<double> height(static_cast<size_t>(n), 0.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::RowVector3d d = P.row(i) - T.row(i);
    // A vertex without a normal (degenerate ring) counts its whole offset.
    height[static_cast<size_t>(i)] =
        N.row(i).squaredNorm() > 0 ? std::abs(d.dot(N.row(i))) : d.norm();
  }
  // Each feature vertex's peak: the local maximum it reaches by steepest
  // ascent through feature vertices, so a small feature joined to a tall one
  // down their tails is measured against its own top.
  std::vector<int> up(static_cast<size_t>(n), -1);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!mask[static_cast<size_t>(i)]) continue;
    int best = static_cast<int>(i);
    for (const auto vh : patch.vv_range(Mesh::VertexHandle(static_cast<int>(i)))) {
      const int j = vh.idx();
      if (mask[static_cast<size_t>(j)] && height[static_cast<size_t>(j)] > height[static_cast<size_t>(best)])
        best = j;
    }
    up[static_cast<size_t>(i)] = best;
  }
  std::vector<int> top(static_cast<size_t>(n), -1);
  std::vector<int> path;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!mask[static_cast<size_t>(i)] || top[static_cast<size_t>(i)] >= 0) continue;
    path.clear();
    int v = static_cast<int>(i);
    // Heights strictly increase along the path, so it ends.
    while (top[static_cast<size_t>(v)] < 0 && up[static_cast<size_t>(v)] != v) {
      path.push_back(v);
      v = up[static_cast<size_t>(v)];
    }
    const int t = top[static_cast<size_t>(v)] >= 0 ? top[static_cast<size_t>(v)] : v;
    top[static_cast<size_t>(v)] = t;
    for (int w : path) top[static_cast<size_t>(w)] = t;
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!mask[static_cast<size_t>(i)]) continue;
    const int t = top[static_cast<size_t>(i)];
    if (t != i && height[static_cast<size_t>(i)] <= fraction * height[static_cast<size_t>(t)])
      anchors.push_back(static_cast<int>(i));
  }
  std::sort(anchors.begin(), anchors.end());
  return anchors;
}

MatX3 transported_detail(const Mesh& patch, const Mesh& thin_plate,
                         const Eigen::Ref<const MatX3>& fitted, const std::vector<int>& vertices) {
  check_same_size(patch, thin_plate);
  const auto n = static_cast<Eigen::Index>(patch.n_vertices());
  if (fitted.rows() != n)
    throw InvalidInput("the fitted thin-plate has " + std::to_string(fitted.rows()) +
                       " rows, the patch " + std::to_string(n) + " vertices");
  const MatX3 P = points(patch), T = points(thin_plate);
  MatX3 Q(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t k = 0; k < vertices.size(); ++k) {
    const int i = vertices[k];
    if (i < 0 || i >= n) throw InvalidInput("a vertex index is out of range");
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto vh : thin_plate.vv_range(Mesh::VertexHandle(i))) {
      const int j = vh.idx();
      C += (fitted.row(j) - fitted.row(i)).transpose() * (T.row(j) - T.row(i));
    }
    const Eigen::Matrix3d R = solvers::closest_rotation(C);
    Q.row(static_cast<Eigen::Index>(k)) =
        fitted.row(i) + (R * (P.row(i) - T.row(i)).transpose()).transpose();
  }
  return Q;
}

}  // namespace blend
