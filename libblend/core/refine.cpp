#include "libblend/core/refine.h"

#include <cmath>
#include <queue>
#include <string>
#include <utility>

#include "libblend/core/errors.h"

namespace blend {

BisectResult bisect_long_edges(Mesh& mesh, double max_edge, int max_added_vertices,
                               const std::function<bool(FH)>& selected,
                               const std::function<void(const EdgeSplit&)>& on_split) {
  if (!std::isfinite(max_edge) || !(max_edge > 0.0))
    throw InvalidInput("refinement: the edge length must be positive and finite, got " +
                       std::to_string(max_edge));
  if (max_added_vertices < 0)
    throw InvalidInput("refinement: the vertex cap must be >= 0, got " +
                       std::to_string(max_added_vertices));
  BisectResult r;
  auto is_selected = [&](FH f) { return f.is_valid() && selected(f); };
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry> queue;
  auto push_edges_of = [&](FH f) {
    if (!is_selected(f)) return;
    for (auto h : mesh.fh_range(f)) {
      const double len = mesh.calc_edge_length(h);
      if (len > max_edge) queue.emplace(len, h.edge().idx());
    }
  };
  for (auto f : mesh.faces()) push_edges_of(f);

  EdgeSplit s;
  // Splits eh at its midpoint and reports it.
  auto split_edge = [&](EH eh) {
    const HH h[2] = {mesh.halfedge_handle(eh, 0), mesh.halfedge_handle(eh, 1)};
    s.faces[0] = mesh.face_handle(h[0]);
    s.faces[1] = mesh.face_handle(h[1]);
    s.a = mesh.from_vertex_handle(h[0]);
    s.b = mesh.to_vertex_handle(h[0]);
    for (int k = 0; k < 2; ++k)
      s.opposite[k] = s.faces[k].is_valid() ? mesh.to_vertex_handle(mesh.next_halfedge_handle(h[k]))
                                            : VH();
    s.vertex = mesh.add_vertex(0.5 * (mesh.point(s.a) + mesh.point(s.b)));
    mesh.split(eh, s.vertex);
    ++r.vertices_added;
    s.around.clear();
    s.side.clear();
    for (auto f : mesh.vf_range(s.vertex)) {
      // The faces holding faces[0]'s opposite vertex came out of faces[0].
      bool from0 = false;
      if (s.opposite[0].is_valid())
        for (auto v : mesh.fv_range(f)) from0 = from0 || v == s.opposite[0];
      s.around.push_back(f);
      s.side.push_back(from0 ? 0 : 1);
    }
    if (on_split) on_split(s);
    for (FH f : s.around) push_edges_of(f);
  };
  // The longest edge of f (ties: the lowest index, so the choice is stable).
  auto longest = [&](FH f) {
    EH best;
    double best_len = -1.0;
    for (auto h : mesh.fh_range(f)) {
      const double len = mesh.calc_edge_length(h);
      if (len > best_len || (len == best_len && h.edge().idx() < best.idx())) {
        best_len = len;
        best = h.edge();
      }
    }
    return best;
  };
  // Rivara's longest-edge propagation: before eh is split, a neighbour whose
  // longest edge is another one has that edge split first (recursively),
  // so that every split cuts a face across its longest edge and no sliver
  // is left in a face that is not refined itself.
  std::vector<EH> path;
  auto conforming_split = [&](EH eh) {
    path.assign(1, eh);
    while (!path.empty()) {
      if (r.vertices_added >= max_added_vertices) {
        r.limit_reached = true;
        return;
      }
      const EH e = path.back();
      EH next;
      for (int k = 0; k < 2 && !next.is_valid(); ++k) {
        const FH f = mesh.face_handle(mesh.halfedge_handle(e, k));
        if (!f.is_valid()) continue;
        const EH l = longest(f);
        if (l != e && mesh.calc_edge_length(l) > mesh.calc_edge_length(e)) next = l;
      }
      if (next.is_valid()) {
        path.push_back(next);
      } else {
        split_edge(e);
        path.pop_back();
      }
    }
  };
  while (!queue.empty()) {
    const auto [len0, ei] = queue.top();
    queue.pop();
    const EH eh(ei);
    const double len = mesh.calc_edge_length(eh);
    if (len != len0 || len <= max_edge) continue;  // stale entry
    if (!is_selected(mesh.face_handle(mesh.halfedge_handle(eh, 0))) &&
        !is_selected(mesh.face_handle(mesh.halfedge_handle(eh, 1))))
      continue;
    conforming_split(eh);
    if (r.limit_reached) return r;
  }
  return r;
}

}  // namespace blend
