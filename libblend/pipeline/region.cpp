#include "libblend/pipeline/region.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>

#include "libblend/core/errors.h"
#include "libblend/core/topology.h"
#include "libblend/core/validate.h"

namespace blend {

std::vector<double> edge_geodesic_distance(const Mesh& mesh, const std::vector<int>& sources,
                                           double max_distance, const std::vector<double>* start,
                                           std::vector<int>* nearest) {
  const int n = static_cast<int>(mesh.n_vertices());
  if (start && start->size() != sources.size())
    throw InvalidInput("geodesic distance: " + std::to_string(start->size()) +
                       " start values for " + std::to_string(sources.size()) + " sources");
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<int> label(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  for (size_t k = 0; k < sources.size(); ++k) {
    const int s = sources[k];
    if (s < 0 || s >= n)
      throw InvalidInput("geodesic source " + std::to_string(s) + " out of range");
    const double d0 = start ? (*start)[k] : 0.0;
    if (d0 < dist[s]) {
      dist[s] = d0;
      label[s] = static_cast<int>(k);
      heap.emplace(d0, s);
    }
  }
  const auto X = points(mesh);
  while (!heap.empty()) {
    const auto [d, v] = heap.top();
    heap.pop();
    if (d > dist[v]) continue;
    for (auto w : mesh.vv_range(VH(v))) {
      const double nd = d + (X.row(w.idx()) - X.row(v)).norm();
      if (max_distance > 0 && nd > max_distance) continue;
      if (nd < dist[w.idx()]) {
        dist[w.idx()] = nd;
        label[w.idx()] = label[v];
        heap.emplace(nd, w.idx());
      }
    }
  }
  if (nearest) *nearest = std::move(label);
  return dist;
}

namespace {

// Edge-connected components of a face subset (label −1 outside).
std::vector<int> face_components(const Mesh& mesh, const std::vector<char>& in, int& count) {
  std::vector<int> label(mesh.n_faces(), -1);
  count = 0;
  std::vector<int> stack;
  for (auto f0 : mesh.faces()) {
    if (!in[f0.idx()] || label[f0.idx()] >= 0) continue;
    label[f0.idx()] = count;
    stack.push_back(f0.idx());
    while (!stack.empty()) {
      const FH f(stack.back());
      stack.pop_back();
      for (auto g : mesh.ff_range(f)) {
        if (in[g.idx()] && label[g.idx()] < 0) {
          label[g.idx()] = count;
          stack.push_back(g.idx());
        }
      }
    }
    ++count;
  }
  return label;
}

}  // namespace

Region extract_region(const Mesh& base, const std::vector<int>& seeds,
                      const RegionOptions& options) {
  const int n = static_cast<int>(base.n_vertices());
  if (seeds.empty()) throw InvalidInput("region: no seed vertices");
  for (int s : seeds)
    if (s < 0 || s >= n)
      throw InvalidInput("region: seed vertex " + std::to_string(s) + " out of range [0, " +
                         std::to_string(n) + ")");
  std::vector<double> dist;
  if (options.method == RegionMethod::Rings) {
    if (options.rings < 0) throw InvalidInput("region: rings must be >= 0");
    const auto rd = ring_distance(base, seeds, options.rings);
    dist.resize(rd.size());
    for (size_t i = 0; i < rd.size(); ++i)
      dist[i] = rd[i] >= 0 ? rd[i] : std::numeric_limits<double>::infinity();
  } else if (!options.seed_radius.empty()) {
    if (options.seed_radius.size() != seeds.size())
      throw InvalidInput("region: " + std::to_string(options.seed_radius.size()) +
                         " seed radii for " + std::to_string(seeds.size()) + " seeds");
    std::vector<double> start(seeds.size());
    for (size_t k = 0; k < seeds.size(); ++k) {
      if (!(options.seed_radius[k] > 0) || !std::isfinite(options.seed_radius[k]))
        throw InvalidInput("region: seed radii must be positive");
      start[k] = -options.seed_radius[k];
    }
    dist = edge_geodesic_distance(base, seeds, 0.0, &start);
    for (auto& d : dist) d = d <= 0 ? 0.0 : std::numeric_limits<double>::infinity();
  } else {
    if (!(options.radius > 0) || !std::isfinite(options.radius))
      throw InvalidInput("region: geodesic radius must be positive, got " +
                         std::to_string(options.radius));
    dist = edge_geodesic_distance(base, seeds, options.radius);
  }

  // Faces with all three vertices selected.
  std::vector<char> in(base.n_faces(), 0);
  for (auto f : base.faces()) {
    bool all = true;
    for (auto v : base.fv_range(f)) all = all && std::isfinite(dist[v.idx()]);
    in[f.idx()] = all;
  }
  if (std::find(in.begin(), in.end(), 1) == in.end())
    throw TopologyError("region: no base face lies within the region around the seeds; grow it");

  // Keep the component holding the most seeds.
  int count = 0;
  auto label = face_components(base, in, count);
  if (count > 1) {
    std::vector<int> votes(count, 0);
    for (int s : seeds)
      for (auto f : base.vf_range(VH(s)))
        if (label[f.idx()] >= 0) {
          ++votes[label[f.idx()]];
          break;
        }
    const int keep = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
    for (auto f : base.faces()) in[f.idx()] = label[f.idx()] == keep;
  }

  // Only the base's connected piece holding the selection can hold its
  // holes: other pieces (an eye, a tooth of a sculpt) are not enclosed by it.
  std::vector<char> piece(base.n_faces(), 1);
  {
    int pieces = 0;
    const auto all = face_components(base, piece, pieces);
    int mine = -1;
    for (auto f : base.faces())
      if (in[f.idx()]) {
        mine = all[f.idx()];
        break;
      }
    for (auto f : base.faces()) piece[f.idx()] = all[f.idx()] == mine;
  }

  Region region;
  for (int round = 0;; ++round) {
    // Fill enclosed holes: complement components (within the selection's
    // piece of the base) that do not reach the base boundary, except the
    // outer one.
    std::vector<char> out(base.n_faces());
    for (size_t f = 0; f < out.size(); ++f) out[f] = !in[f] && piece[f];
    int nc = 0;
    const auto cl = face_components(base, out, nc);
    if (nc == 0) {
      bool open = false;
      for (auto h : base.halfedges())
        if (base.is_boundary(h)) {
          open = true;
          break;
        }
      if (!open)
        throw TopologyError("region covers the whole closed base; it cannot be flattened as a "
                            "disk (use a smaller region or fewer rings)");
    }
    std::vector<int> size(nc, 0);
    std::vector<char> on_boundary(nc, 0);
    for (auto f : base.faces()) {
      const int c = cl[f.idx()];
      if (c < 0) continue;
      ++size[c];
      for (auto h : base.fh_range(f))
        if (base.is_boundary(base.opposite_halfedge_handle(h))) on_boundary[c] = 1;
    }
    int outer = -1;
    if (std::find(on_boundary.begin(), on_boundary.end(), 1) == on_boundary.end())
      outer = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
    for (int c = 0; c < nc; ++c) {
      if (c == outer || on_boundary[c]) continue;
      ++region.holes_filled;
      for (auto f : base.faces())
        if (cl[f.idx()] == c) in[f.idx()] = 1;
    }
    // Bow-tie vertices: selected faces around a vertex forming several fans.
    bool fixed_any = false;
    for (auto v : base.vertices()) {
      int fans = 0;
      bool any_in = false;
      for (auto h : base.voh_range(v)) {
        const auto f = base.face_handle(h);
        const bool cur = f.is_valid() && in[f.idx()];
        const auto fp = base.face_handle(base.opposite_halfedge_handle(h));
        const bool prev = fp.is_valid() && in[fp.idx()];
        any_in = any_in || cur;
        if (cur && !prev) ++fans;
      }
      if (any_in && fans > 1) {
        for (auto f : base.vf_range(v)) in[f.idx()] = 1;
        ++region.bowties_fixed;
        fixed_any = true;
      }
    }
    if (!fixed_any) break;
    if (round >= 8)
      throw TopologyError("region: could not make the selection manifold around its vertices");
  }

  // Build the region mesh.
  std::vector<int> local(static_cast<size_t>(n), -1);
  for (auto f : base.faces()) {
    if (!in[f.idx()]) continue;
    for (auto v : base.fv_range(f)) local[v.idx()] = 0;
  }
  for (int v = 0; v < n; ++v)
    if (local[v] == 0) {
      local[v] = static_cast<int>(region.base_vertex.size());
      region.base_vertex.push_back(v);
    }
  const auto X = points(base);
  MatX3 V(static_cast<Eigen::Index>(region.base_vertex.size()), 3);
  for (size_t i = 0; i < region.base_vertex.size(); ++i)
    V.row(static_cast<Eigen::Index>(i)) = X.row(region.base_vertex[i]);
  std::vector<std::array<int, 3>> tris;
  for (auto f : base.faces()) {
    if (!in[f.idx()]) continue;
    std::array<int, 3> t{};
    int k = 0;
    for (auto v : base.fv_range(f)) t[k++] = local[v.idx()];
    tris.push_back(t);
    region.base_face.push_back(f.idx());
    for (auto h : base.fh_range(f))
      if (base.is_boundary(base.opposite_halfedge_handle(h))) region.touches_base_boundary = true;
  }
  MatX3i F(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i)
    F.row(static_cast<Eigen::Index>(i)) << tris[i][0], tris[i][1], tris[i][2];
  region.mesh = make_mesh(V, F);
  for (int s : seeds)
    if (local[s] < 0) ++region.seeds_excluded;
  region.seed_distance.resize(region.base_vertex.size());
  for (size_t i = 0; i < region.base_vertex.size(); ++i)
    region.seed_distance[i] = dist[region.base_vertex[i]];

  const auto report = validate(region.mesh);
  if (report.boundary_loops == 1 && report.euler_characteristic < 1) {
    throw TopologyError("the base region has a handle (genus " + std::to_string(report.genus) +
                        "): it cannot be flattened; use a smaller region or references away "
                        "from the handle");
  }
  if (report.boundary_loops != 1 || report.euler_characteristic != 1) {
    throw TopologyError("the base region is not a topological disk (" +
                        std::to_string(report.boundary_loops) + " boundary loops, Euler " +
                        "characteristic " + std::to_string(report.euler_characteristic) +
                        "); it probably reaches several parts of the base's boundary");
  }
  return region;
}

}  // namespace blend
