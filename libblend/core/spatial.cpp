#include "libblend/core/spatial.h"

#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace blend {

struct PointTree::Impl {
  using Tree = nanoflann::KDTreeEigenMatrixAdaptor<MatX3, 3, nanoflann::metric_L2_Simple, true>;
  MatX3 data;
  std::unique_ptr<Tree> tree;
};

PointTree::PointTree(const Eigen::Ref<const MatX3>& points) : impl_(std::make_unique<Impl>()) {
  impl_->data = points;
  if (impl_->data.rows() > 0) {
    impl_->tree = std::make_unique<Impl::Tree>(3, std::cref(impl_->data), 16);
    impl_->tree->index->buildIndex();
  }
}
PointTree::~PointTree() = default;
PointTree::PointTree(PointTree&&) noexcept = default;
PointTree& PointTree::operator=(PointTree&&) noexcept = default;

Eigen::Index PointTree::size() const { return impl_->data.rows(); }

PointTree::Hit PointTree::nearest(const Eigen::Vector3d& q) const {
  const auto hits = nearest(q, 1);
  return hits.empty() ? Hit{} : hits.front();
}

std::vector<PointTree::Hit> PointTree::nearest(const Eigen::Vector3d& q, int k) const {
  std::vector<Hit> out;
  if (!impl_->tree || k <= 0) return out;
  const auto kk = static_cast<size_t>(std::min<Eigen::Index>(k, impl_->data.rows()));
  std::vector<Eigen::Index> idx(kk);
  std::vector<double> d2(kk);
  nanoflann::KNNResultSet<double, Eigen::Index> result(kk);
  result.init(idx.data(), d2.data());
  impl_->tree->index->findNeighbors(result, q.data(), nanoflann::SearchParams());
  for (size_t i = 0; i < result.size(); ++i)
    out.push_back({static_cast<int>(idx[i]), d2[i]});
  return out;
}

// ---- TriangleLocator2 --------------------------------------------------------

TriangleLocator2::TriangleLocator2(const Eigen::Ref<const MatX2>& uv,
                                   const Eigen::Ref<const MatX3i>& F)
    : uv_(uv), F_(F) {
  if (uv_.rows() == 0 || F_.rows() == 0) {
    lo_.setZero();
    cell_.setOnes();
    start_.assign(2, 0);
    return;
  }
  lo_ = uv_.colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = uv_.colwise().maxCoeff().transpose();
  const Eigen::Vector2d ext = (hi - lo_).cwiseMax(1e-300);
  const double cells = std::max(1.0, static_cast<double>(F_.rows()) / 2.0);
  const double aspect = ext.x() / ext.y();
  nx_ = std::clamp(static_cast<int>(std::ceil(std::sqrt(cells * aspect))), 1, 4096);
  ny_ = std::clamp(static_cast<int>(std::ceil(cells / nx_)), 1, 4096);
  cell_ = Eigen::Vector2d(ext.x() / nx_, ext.y() / ny_);
  // Two passes (count, fill) into CSR bins.
  std::vector<int> count(static_cast<size_t>(nx_) * ny_ + 1, 0);
  auto for_cells = [&](Eigen::Index f, auto&& fn) {
    Eigen::Vector2d a = uv_.row(F_(f, 0)).transpose(), b = a;
    for (int k = 1; k < 3; ++k) {
      a = a.cwiseMin(uv_.row(F_(f, k)).transpose());
      b = b.cwiseMax(uv_.row(F_(f, k)).transpose());
    }
    int i0, i1, j0, j1;
    cell_range(a, b, i0, i1, j0, j1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) fn(j * nx_ + i);
  };
  for (Eigen::Index f = 0; f < F_.rows(); ++f) for_cells(f, [&](int c) { ++count[c + 1]; });
  start_.assign(count.size(), 0);
  for (size_t c = 1; c < count.size(); ++c) start_[c] = start_[c - 1] + count[c];
  items_.assign(static_cast<size_t>(start_.back()), 0);
  std::vector<int> fill(start_.begin(), start_.end() - 1);
  for (Eigen::Index f = 0; f < F_.rows(); ++f)
    for_cells(f, [&](int c) { items_[fill[c]++] = static_cast<int>(f); });
}

void TriangleLocator2::cell_range(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int& i0,
                                  int& i1, int& j0, int& j1) const {
  auto ci = [&](double x) {
    return std::clamp(static_cast<int>(std::floor((x - lo_.x()) / cell_.x())), 0, nx_ - 1);
  };
  auto cj = [&](double y) {
    return std::clamp(static_cast<int>(std::floor((y - lo_.y()) / cell_.y())), 0, ny_ - 1);
  };
  i0 = ci(a.x());
  i1 = ci(b.x());
  j0 = cj(a.y());
  j1 = cj(b.y());
}

TrianglePoint closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, {1.0, 0.0, 0.0}};  // vertex a
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, {0.0, 1.0, 0.0}};  // vertex b
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {  // edge ab
    const double v = d1 / (d1 - d3);
    return {a + v * ab, {1.0 - v, v, 0.0}};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, {0.0, 0.0, 1.0}};  // vertex c
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {  // edge ac
    const double w = d2 / (d2 - d6);
    return {a + w * ac, {1.0 - w, 0.0, w}};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {  // edge bc
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b + w * (c - b), {0.0, 1.0 - w, w}};
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0.0)) return {a, {1.0, 0.0, 0.0}};  // degenerate triangle
  const double v = vb / denom, w = vc / denom;
  return {a + ab * v + ac * w, {1.0 - v - w, v, w}};  // face
}

Eigen::Vector3d barycentric_2d(const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                               const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const Eigen::Vector2d v0 = b - a, v1 = c - a, v2 = q - a;
  const double den = v0.x() * v1.y() - v1.x() * v0.y();
  if (den == 0.0) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const double l1 = (v2.x() * v1.y() - v1.x() * v2.y()) / den;
  const double l2 = (v0.x() * v2.y() - v2.x() * v0.y()) / den;
  return {1.0 - l1 - l2, l1, l2};
}

namespace {

// Closest point of segment [a, b] to q.
Eigen::Vector2d closest_on_segment(const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                                   const Eigen::Vector2d& b) {
  const Eigen::Vector2d d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((q - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return a + t * d;
}

}  // namespace

TriangleLocator2::Location TriangleLocator2::locate(const Eigen::Vector2d& q,
                                                    double tolerance) const {
  Location best;
  best.distance = std::numeric_limits<double>::infinity();
  if (F_.rows() == 0) return Location{};
  const Eigen::Vector2d r = Eigen::Vector2d::Constant(std::max(tolerance, 0.0));
  int i0, i1, j0, j1;
  cell_range(q - r, q + r, i0, i1, j0, j1);
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const int c = j * nx_ + i;
      for (int k = start_[c]; k < start_[c + 1]; ++k) {
        const int f = items_[k];
        const Eigen::Vector2d a = uv_.row(F_(f, 0)).transpose(), b = uv_.row(F_(f, 1)).transpose(),
                              cc = uv_.row(F_(f, 2)).transpose();
        const Eigen::Vector3d w = barycentric_2d(q, a, b, cc);
        if (!w.allFinite()) continue;
        if (w.minCoeff() >= 0.0) return Location{f, w, 0.0};
        // Outside: distance to the triangle's boundary.
        Eigen::Vector2d p = closest_on_segment(q, a, b);
        double d = (q - p).norm();
        for (const auto& [s, t] : {std::pair{b, cc}, std::pair{cc, a}}) {
          const Eigen::Vector2d pp = closest_on_segment(q, s, t);
          const double dd = (q - pp).norm();
          if (dd < d) {
            d = dd;
            p = pp;
          }
        }
        if (d <= tolerance && d < best.distance) {
          best.face = f;
          best.bary = barycentric_2d(p, a, b, cc).cwiseMax(0.0);
          best.bary /= best.bary.sum();
          best.distance = d;
        }
      }
    }
  if (best.face < 0) return Location{};
  return best;
}

}  // namespace blend
