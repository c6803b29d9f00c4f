#include "libblend/pipeline/placement.h"

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <memory>
#include <set>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/spatial.h"
#include "libblend/core/surface_tree.h"
#include "solvers/common/parallel.h"

namespace blend {

namespace {

void refuse_far(double closest, double size, const AutoReferenceOptions& options) {
  if (closest > options.max_distance * size) {
    throw InvalidInput("the patch is " + std::to_string(closest) +
                       " away from the base, more than " + std::to_string(options.max_distance) +
                       " × its size (" + std::to_string(size) +
                       "): place it near the base or give references explicitly");
  }
}

// The paper's: k closest (patch vertex, base vertex) pairs.
std::vector<Reference> closest_vertex_pairs(const Mesh& patch, const Mesh& base,
                                            const AutoReferenceOptions& options) {
  const PointTree tree(points(base));
  const auto P = points(patch);
  struct Pair {
    double d2;
    int p, b;
  };
  std::vector<Pair> pairs(static_cast<size_t>(P.rows()));
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const auto hit = tree.nearest(P.row(i).transpose());
    pairs[static_cast<size_t>(i)] = {hit.squared_distance, static_cast<int>(i), hit.index};
  }
  const auto k = std::min<size_t>(static_cast<size_t>(options.k), pairs.size());
  std::partial_sort(pairs.begin(), pairs.begin() + static_cast<std::ptrdiff_t>(k), pairs.end(),
                    [](const Pair& a, const Pair& b) {
                      return a.d2 < b.d2 || (a.d2 == b.d2 && a.p < b.p);
                    });
  refuse_far(std::sqrt(pairs.front().d2), bounding_box_diagonal(patch), options);
  std::vector<Reference> refs;
  for (size_t i = 0; i < k; ++i) refs.push_back({pairs[i].p, pairs[i].b, -1, {}});
  return refs;
}

// Surface distances of the patch vertices in `which`, on all threads (each
// query is independent, so the values do not depend on the thread count).
void surface_distances(const SurfaceTree& tree, const ConstPointsMap& P,
                       const std::vector<int>& which, std::vector<double>& d) {
  constexpr std::size_t kBlock = 2048;
  const std::size_t nb = (which.size() + kBlock - 1) / kBlock;
  solvers::parallel_blocks(solvers::resolve_threads(0), nb, [&](std::size_t b) {
    const std::size_t i1 = std::min(which.size(), (b + 1) * kBlock);
    for (std::size_t i = b * kBlock; i < i1; ++i) {
      const int v = which[i];
      d[static_cast<size_t>(v)] =
          std::sqrt(tree.squared_distance(P.row(v).transpose()));
    }
  });
}

// Surface references spread over the contact footprint.
//
// Only the surface distances that decide something are computed. The
// distance to a surface is 1-Lipschitz, so a vertex v within r of a vertex
// s whose distance d(s) is known has d(v) ∈ [d(s) − r, d(s) + r]. The patch
// vertices are binned into cubes of 4 mean edge lengths; the lowest-indexed
// vertex of each cube is evaluated, which bounds every other vertex of it.
// Exactly evaluated are then: the vertices whose lower bound is below the
// smallest known distance (the closest vertex is among them), and those whose
// bounds straddle the band's upper end (membership undecided). The band's
// members are the same as with every distance computed; they are taken in
// vertex order.
std::vector<Reference> spread_surface_points(const Mesh& patch, const Mesh& base,
                                             const AutoReferenceOptions& options) {
  const auto P = points(patch);
  const double size = bounding_box_diagonal(patch);
  // Only the base near the patch: every surface point within max_distance ×
  // size of a patch vertex lies in the patch's box grown by that much.
  const Eigen::Vector3d reach = Eigen::Vector3d::Constant(options.max_distance * size);
  const Eigen::Vector3d lo = P.colwise().minCoeff().transpose() - reach;
  const Eigen::Vector3d hi = P.colwise().maxCoeff().transpose() + reach;
  std::unique_ptr<SurfaceTree> tree;
  try {
    tree = std::make_unique<SurfaceTree>(base, lo, hi);
  } catch (const InvalidInput&) {
    throw InvalidInput("the patch is more than " + std::to_string(options.max_distance) +
                       " × its size (" + std::to_string(size) +
                       ") away from the base: no base face lies that near; place it near the "
                       "base or give references explicitly");
  }
  const auto n = static_cast<size_t>(P.rows());
  constexpr double kUnknown = -1.0;
  std::vector<double> d(n, kUnknown);
  // Cubes of the patch's vertices and their representatives.
  const double cell = 4.0 * mean_edge_length(patch);
  const Eigen::RowVector3d pmin = P.colwise().minCoeff();
  std::vector<std::pair<std::uint64_t, int>> key(n);
  for (size_t i = 0; i < n; ++i) {
    std::uint64_t k = 0;
    for (int c = 0; c < 3; ++c) {
      const double x = cell > 0 ? (P(static_cast<Eigen::Index>(i), c) - pmin[c]) / cell : 0.0;
      k = (k << 21) | (static_cast<std::uint64_t>(std::min(x, 2097151.0)) & 0x1FFFFF);
    }
    key[i] = {k, static_cast<int>(i)};
  }
  std::sort(key.begin(), key.end());
  std::vector<int> rep(n), reps;
  for (size_t i = 0; i < n; ++i) {
    if (i == 0 || key[i].first != key[i - 1].first) reps.push_back(key[i].second);
    rep[static_cast<size_t>(key[i].second)] = reps.back();
  }
  key.clear();
  key.shrink_to_fit();
  surface_distances(*tree, P, reps, d);
  std::vector<double> radius(n);
  for (size_t i = 0; i < n; ++i)
    radius[i] = (P.row(static_cast<Eigen::Index>(i)) - P.row(rep[i])).norm();
  // Round-off allowance of the bounds.
  const double slack = 1e-12 * std::max(size, 1.0);
  auto lower = [&](size_t i) { return d[static_cast<size_t>(rep[i])] - radius[i] - slack; };
  auto upper = [&](size_t i) { return d[static_cast<size_t>(rep[i])] + radius[i] + slack; };
  double best = std::numeric_limits<double>::infinity();
  for (int v : reps) best = std::min(best, d[static_cast<size_t>(v)]);
  std::vector<int> todo;
  for (size_t i = 0; i < n; ++i)
    if (d[i] == kUnknown && lower(i) <= best) todo.push_back(static_cast<int>(i));
  surface_distances(*tree, P, todo, d);
  // The closest vertex (lowest index among equals): every vertex not
  // evaluated has a lower bound above an evaluated distance.
  size_t closest = n;
  for (size_t i = 0; i < n; ++i)
    if (d[i] != kUnknown && (closest == n || d[i] < d[closest])) closest = i;
  refuse_far(d[closest], size, options);
  const double top = d[closest] + options.band * size;
  todo.clear();
  for (size_t i = 0; i < n; ++i)
    if (d[i] == kUnknown && lower(i) <= top && upper(i) > top) todo.push_back(static_cast<int>(i));
  surface_distances(*tree, P, todo, d);
  std::vector<int> band;  // vertex order
  for (size_t i = 0; i < n; ++i) {
    const bool in = d[i] != kUnknown ? d[i] <= top : upper(i) <= top;
    if (in) band.push_back(static_cast<int>(i));
  }
  const auto k = std::min<size_t>(static_cast<size_t>(options.k), n);
  if (band.size() < k) {
    // Fewer than k in the band: the k closest vertices are the candidates.
    std::vector<int> rest;
    for (size_t i = 0; i < n; ++i)
      if (d[i] == kUnknown) rest.push_back(static_cast<int>(i));
    surface_distances(*tree, P, rest, d);
    std::vector<int> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = static_cast<int>(i);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return d[a] < d[b]; });
    band.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k));
    std::sort(band.begin(), band.end());
  }
  // Farthest-point sampling among the candidates, from the closest vertex.
  const size_t m = band.size();
  std::vector<double> gap(m, std::numeric_limits<double>::infinity());
  std::vector<Reference> refs;
  int v = static_cast<int>(closest);
  for (size_t r = 0; r < k; ++r) {
    const auto hit = tree->closest(P.row(v).transpose());
    refs.push_back({v, -1, hit.face, hit.bary});
    const Eigen::RowVector3d pv = P.row(v);
    size_t far = 0;
    for (size_t c = 0; c < m; ++c) {
      gap[c] = std::min(gap[c], (P.row(band[c]) - pv).squaredNorm());
      if (gap[c] > gap[far]) far = c;
    }
    v = band[far];
  }
  return refs;
}

}  // namespace

std::vector<Reference> auto_references(const Mesh& patch, const Mesh& base,
                                       const AutoReferenceOptions& options) {
  if (options.k < 2)
    throw InvalidInput("auto references: k must be at least 2, got " + std::to_string(options.k));
  if (patch.n_vertices() == 0 || base.n_vertices() == 0)
    throw InvalidInput("auto references: empty patch or base");
  return options.strategy == ReferenceStrategy::closest
             ? closest_vertex_pairs(patch, base, options)
             : spread_surface_points(patch, base, options);
}

void check_references(const std::vector<Reference>& refs, const Mesh& patch, const Mesh& base) {
  if (refs.size() < 2)
    throw InvalidInput("at least 2 placement references are needed, got " +
                       std::to_string(refs.size()));
  const int np = static_cast<int>(patch.n_vertices());
  const int nv = static_cast<int>(base.n_vertices());
  const int nf = static_cast<int>(base.n_faces());
  std::set<int> used;
  for (size_t r = 0; r < refs.size(); ++r) {
    const auto& ref = refs[r];
    const std::string who = "reference " + std::to_string(r) + ": ";
    if (ref.patch_vertex < 0 || ref.patch_vertex >= np)
      throw InvalidInput(who + "patch vertex " + std::to_string(ref.patch_vertex) +
                         " out of range [0, " + std::to_string(np) + ")");
    if (!used.insert(ref.patch_vertex).second)
      throw InvalidInput(who + "patch vertex " + std::to_string(ref.patch_vertex) +
                         " is referenced twice");
    if ((ref.base_vertex >= 0) == (ref.base_face >= 0))
      throw InvalidInput(who + "give exactly one of a base vertex or a base face");
    if (ref.base_vertex >= nv)
      throw InvalidInput(who + "base vertex " + std::to_string(ref.base_vertex) +
                         " out of range [0, " + std::to_string(nv) + ")");
    if (ref.base_face >= nf)
      throw InvalidInput(who + "base face " + std::to_string(ref.base_face) +
                         " out of range [0, " + std::to_string(nf) + ")");
    if (ref.base_face >= 0 && (!ref.bary.allFinite() || ref.bary.minCoeff() < -1e-9 ||
                               std::abs(ref.bary.sum() - 1.0) > 1e-6))
      throw InvalidInput(who + "barycentric weights must be non-negative and sum to 1");
  }
}

Eigen::Vector3d reference_point(const Mesh& base, const Reference& ref) {
  const auto X = points(base);
  if (ref.base_vertex >= 0) return X.row(ref.base_vertex).transpose();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  int k = 0;
  for (auto v : base.fv_range(FH(ref.base_face))) p += ref.bary[k++] * X.row(v.idx()).transpose();
  return p;
}

std::vector<int> reference_seeds(const Mesh& base, const std::vector<Reference>& refs) {
  std::vector<int> seeds;
  for (const auto& r : refs) {
    if (r.base_vertex >= 0) {
      seeds.push_back(r.base_vertex);
    } else {
      for (auto v : base.fv_range(FH(r.base_face))) seeds.push_back(v.idx());
    }
  }
  std::sort(seeds.begin(), seeds.end());
  seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
  return seeds;
}

}  // namespace blend
