#include "libblend/core/topology.h"

#include <algorithm>
#include <deque>
#include <string>

#include "libblend/core/errors.h"

namespace blend {

std::vector<std::vector<int>> boundary_loops(const Mesh& mesh) {
  std::vector<char> visited(mesh.n_halfedges(), 0);
  std::vector<std::vector<int>> loops;
  for (auto h : mesh.halfedges()) {
    if (!mesh.is_boundary(h) || visited[h.idx()]) continue;
    std::vector<int> loop;
    auto cur = h;
    // A manifold boundary is a simple cycle; the bound guards against
    // corrupted connectivity.
    for (size_t guard = 0; guard <= mesh.n_halfedges(); ++guard) {
      visited[cur.idx()] = 1;
      loop.push_back(mesh.from_vertex_handle(cur).idx());
      cur = mesh.next_halfedge_handle(cur);
      if (cur == h) break;
    }
    auto it = std::min_element(loop.begin(), loop.end());
    std::rotate(loop.begin(), it, loop.end());
    loops.push_back(std::move(loop));
  }
  std::sort(loops.begin(), loops.end(),
            [](const auto& a, const auto& b) { return a.front() < b.front(); });
  return loops;
}

std::vector<int> ring_distance(const Mesh& mesh, const std::vector<int>& seeds, int k) {
  const int n = static_cast<int>(mesh.n_vertices());
  std::vector<int> dist(n, -1);
  std::deque<int> queue;
  for (int s : seeds) {
    if (s < 0 || s >= n) {
      throw InvalidInput("seed vertex " + std::to_string(s) + " out of range [0, " +
                         std::to_string(n) + ")");
    }
    if (dist[s] != 0) {
      dist[s] = 0;
      queue.push_back(s);
    }
  }
  while (!queue.empty()) {
    const int v = queue.front();
    queue.pop_front();
    if (k >= 0 && dist[v] >= k) continue;
    for (auto w : mesh.vv_range(VH(v))) {
      if (dist[w.idx()] < 0) {
        dist[w.idx()] = dist[v] + 1;
        queue.push_back(w.idx());
      }
    }
  }
  return dist;
}

std::vector<int> k_ring(const Mesh& mesh, const std::vector<int>& seeds, int k) {
  if (k < 0) throw InvalidInput("k_ring: k must be >= 0, got " + std::to_string(k));
  const auto dist = ring_distance(mesh, seeds, k);
  std::vector<int> out;
  for (int i = 0; i < static_cast<int>(dist.size()); ++i)
    if (dist[i] >= 0) out.push_back(i);
  return out;
}

std::vector<std::vector<int>> Components::members() const {
  std::vector<std::vector<int>> out(count);
  for (int i = 0; i < static_cast<int>(label.size()); ++i)
    if (label[i] >= 0) out[label[i]].push_back(i);
  return out;
}

namespace {

Components label_components(const Mesh& mesh, const std::vector<std::uint8_t>* mask) {
  const int n = static_cast<int>(mesh.n_vertices());
  Components c;
  c.label.assign(n, -1);
  std::vector<int> stack;
  for (int s = 0; s < n; ++s) {
    if (c.label[s] >= 0 || (mask && !(*mask)[s])) continue;
    const int id = c.count++;
    c.label[s] = id;
    stack.push_back(s);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (auto w : mesh.vv_range(VH(v))) {
        const int wi = w.idx();
        if (c.label[wi] < 0 && (!mask || (*mask)[wi])) {
          c.label[wi] = id;
          stack.push_back(wi);
        }
      }
    }
  }
  return c;
}

}  // namespace

Components connected_components(const Mesh& mesh) { return label_components(mesh, nullptr); }

Components connected_components(const Mesh& mesh, const std::vector<std::uint8_t>& mask) {
  if (mask.size() != mesh.n_vertices()) {
    throw InvalidInput("connected_components: mask has " + std::to_string(mask.size()) +
                       " entries for " + std::to_string(mesh.n_vertices()) + " vertices");
  }
  return label_components(mesh, &mask);
}

}  // namespace blend
