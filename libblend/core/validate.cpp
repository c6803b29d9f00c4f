#include "libblend/core/validate.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "libblend/core/errors.h"

namespace blend {

namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

std::uint64_t edge_key(int a, int b) {
  const auto lo = static_cast<std::uint64_t>(std::min(a, b));
  const auto hi = static_cast<std::uint64_t>(std::max(a, b));
  return (lo << 32) | hi;
}

void note(int& count, std::vector<int>& examples, int index, int max_examples) {
  ++count;
  if (static_cast<int>(examples.size()) < max_examples) examples.push_back(index);
}

std::string list(const std::vector<int>& ex, int count) {
  std::ostringstream s;
  for (size_t i = 0; i < ex.size(); ++i) s << (i ? ", " : "") << ex[i];
  if (count > static_cast<int>(ex.size())) s << ", ...";
  return s.str();
}

}  // namespace

ValidationReport validate(const Eigen::Ref<const MatX3>& V,
                          const std::vector<std::vector<int>>& faces,
                          const ValidationOptions& options) {
  ValidationReport r;
  const int n = static_cast<int>(V.rows());
  const int mx = options.max_examples;
  r.vertices = n;
  r.faces = static_cast<int>(faces.size());

  for (int i = 0; i < n; ++i)
    if (!V.row(i).allFinite()) note(r.non_finite_vertices, r.example_non_finite, i, mx);

  // Edge incidence: key -> (face count, directed-use balance a->b with a<b).
  struct EdgeUse {
    int faces = 0;
    int forward = 0;  // uses from min to max vertex
  };
  std::unordered_map<std::uint64_t, EdgeUse> edges;
  edges.reserve(faces.size() * 2);
  std::vector<char> referenced(n, 0);
  std::vector<char> face_ok(faces.size(), 0);
  for (int f = 0; f < r.faces; ++f) {
    const auto& fv = faces[f];
    if (fv.size() != 3) note(r.non_triangle_faces, r.example_non_triangle, f, mx);
    bool bad = fv.size() < 3;
    for (size_t k = 0; k < fv.size() && !bad; ++k) {
      if (fv[k] < 0 || fv[k] >= n) bad = true;
      for (size_t l = 0; l < k && !bad; ++l)
        if (fv[k] == fv[l]) bad = true;
    }
    if (bad) {
      note(r.invalid_faces, r.example_invalid, f, mx);
      continue;
    }
    face_ok[f] = 1;
    for (size_t k = 0; k < fv.size(); ++k) {
      const int a = fv[k], b = fv[(k + 1) % fv.size()];
      referenced[a] = 1;
      auto& e = edges[edge_key(a, b)];
      ++e.faces;
      if (a < b) ++e.forward;
    }
    // Degeneracy (triangles directly; polygons by their fan triangles).
    double area = 0.0, longest = 0.0;
    for (size_t k = 0; k < fv.size(); ++k) {
      const Eigen::RowVector3d e = V.row(fv[(k + 1) % fv.size()]) - V.row(fv[k]);
      longest = std::max(longest, e.squaredNorm());
    }
    Eigen::RowVector3d vec_area = Eigen::RowVector3d::Zero();
    for (size_t k = 1; k + 1 < fv.size(); ++k) {
      const Eigen::RowVector3d a = V.row(fv[k]) - V.row(fv[0]);
      const Eigen::RowVector3d b = V.row(fv[k + 1]) - V.row(fv[0]);
      vec_area += 0.5 * a.cross(b);
    }
    area = vec_area.norm();
    if (std::isfinite(area) && !(area > options.degenerate_area_ratio * longest))
      note(r.degenerate_faces, r.example_degenerate, f, mx);
  }
  r.edges = static_cast<int>(edges.size());

  // Per-edge classification, in a deterministic order (sorted keys).
  std::vector<std::uint64_t> keys;
  keys.reserve(edges.size());
  for (const auto& [k, e] : edges) keys.push_back(k);
  std::sort(keys.begin(), keys.end());
  std::vector<std::pair<int, int>> boundary_edges;
  for (auto k : keys) {
    const auto& e = edges[k];
    const int a = static_cast<int>(k >> 32), b = static_cast<int>(k & 0xffffffffu);
    if (e.faces > 2) {
      note(r.non_manifold_edges, r.example_non_manifold_edges, a, mx);
    } else if (e.faces == 2 && e.forward != 1) {
      note(r.inconsistent_edges, r.example_inconsistent, a, mx);
    } else if (e.faces == 1) {
      boundary_edges.emplace_back(a, b);
    }
  }

  // Fans around each vertex: faces incident to v, joined through the
  // manifold edges (2 faces) that contain v.
  std::vector<std::vector<int>> vf(n);
  for (int f = 0; f < r.faces; ++f)
    if (face_ok[f])
      for (int v : faces[f]) vf[v].push_back(f);
  for (int v = 0; v < n; ++v) {
    const auto& inc = vf[v];
    if (inc.size() <= 1) continue;
    UnionFind uf(static_cast<int>(inc.size()));
    std::unordered_map<int, int> first_face_with_neighbor;  // neighbor w -> local face idx
    for (int j = 0; j < static_cast<int>(inc.size()); ++j) {
      const auto& fv = faces[inc[j]];
      const auto m = fv.size();
      const auto pos = static_cast<size_t>(std::find(fv.begin(), fv.end(), v) - fv.begin());
      for (int w : {fv[(pos + 1) % m], fv[(pos + m - 1) % m]}) {
        if (edges[edge_key(v, w)].faces != 2) continue;
        auto [it, inserted] = first_face_with_neighbor.emplace(w, j);
        if (!inserted) uf.unite(it->second, j);
      }
    }
    int fans = 0;
    for (int j = 0; j < static_cast<int>(inc.size()); ++j)
      if (uf.find(j) == j) ++fans;
    if (fans > 1) note(r.non_manifold_vertices, r.example_non_manifold_vertices, v, mx);
  }

  for (int v = 0; v < n; ++v)
    if (!referenced[v]) note(r.isolated_vertices, r.example_isolated, v, mx);

  // Boundary loops: components of the boundary-edge graph.
  {
    UnionFind uf(n);
    std::vector<char> on_boundary(n, 0);
    for (auto [a, b] : boundary_edges) {
      uf.unite(a, b);
      on_boundary[a] = on_boundary[b] = 1;
    }
    for (int v = 0; v < n; ++v)
      if (on_boundary[v] && uf.find(v) == v) ++r.boundary_loops;
  }
  // Face components through shared vertices.
  {
    UnionFind uf(n);
    for (int f = 0; f < r.faces; ++f)
      if (face_ok[f])
        for (size_t k = 1; k < faces[f].size(); ++k) uf.unite(faces[f][0], faces[f][k]);
    for (int v = 0; v < n; ++v)
      if (referenced[v] && uf.find(v) == v) ++r.components;
  }
  int referenced_count = 0;
  for (int v = 0; v < n; ++v) referenced_count += referenced[v];
  int valid_faces = 0;
  for (int f = 0; f < r.faces; ++f) valid_faces += face_ok[f];
  r.euler_characteristic = referenced_count - r.edges + valid_faces;
  if (r.manifold()) {
    const int twice_genus = 2 * r.components - r.euler_characteristic - r.boundary_loops;
    r.genus = twice_genus >= 0 && twice_genus % 2 == 0 ? twice_genus / 2 : -1;
  }
  return r;
}

ValidationReport validate(const Mesh& mesh, const ValidationOptions& options) {
  // The half-edge structure already rules out non-triangles (TriMesh),
  // non-manifold edges and inconsistent orientation; everything else is
  // checked in O(n) on the connectivity, without the soup's hash maps.
  ValidationReport r;
  const int mx = options.max_examples;
  const auto X = points(mesh);
  r.vertices = static_cast<int>(mesh.n_vertices());
  r.faces = static_cast<int>(mesh.n_faces());
  r.edges = static_cast<int>(mesh.n_edges());
  int referenced = 0;
  for (auto v : mesh.vertices()) {
    const int i = v.idx();
    if (!X.row(i).allFinite()) note(r.non_finite_vertices, r.example_non_finite, i, mx);
    if (mesh.is_isolated(v)) {
      note(r.isolated_vertices, r.example_isolated, i, mx);
      continue;
    }
    ++referenced;
    if (!mesh.is_manifold(v)) note(r.non_manifold_vertices, r.example_non_manifold_vertices, i, mx);
  }
  for (auto f : mesh.faces()) {
    Eigen::Vector3d p[3];
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      if (k < 3) p[k] = X.row(v.idx()).transpose();
      ++k;
    }
    if (k != 3) {
      note(r.non_triangle_faces, r.example_non_triangle, f.idx(), mx);
      continue;
    }
    double longest = 0.0;
    for (int e = 0; e < 3; ++e) longest = std::max(longest, (p[(e + 1) % 3] - p[e]).squaredNorm());
    const double area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (std::isfinite(area) && !(area > options.degenerate_area_ratio * longest))
      note(r.degenerate_faces, r.example_degenerate, f.idx(), mx);
  }
  std::vector<char> seen(mesh.n_halfedges(), 0);
  for (auto h : mesh.halfedges()) {
    if (!mesh.is_boundary(h) || seen[h.idx()]) continue;
    ++r.boundary_loops;
    auto cur = h;
    for (size_t guard = 0; guard <= mesh.n_halfedges() && !seen[cur.idx()]; ++guard) {
      seen[cur.idx()] = 1;
      cur = mesh.next_halfedge_handle(cur);
    }
  }
  {
    UnionFind uf(r.vertices);
    for (auto e : mesh.edges()) {
      const auto h = mesh.halfedge_handle(e, 0);
      uf.unite(mesh.from_vertex_handle(h).idx(), mesh.to_vertex_handle(h).idx());
    }
    for (auto v : mesh.vertices())
      if (!mesh.is_isolated(v) && uf.find(v.idx()) == v.idx()) ++r.components;
  }
  r.euler_characteristic = referenced - r.edges + r.faces;
  if (r.manifold()) {
    const int twice_genus = 2 * r.components - r.euler_characteristic - r.boundary_loops;
    r.genus = twice_genus >= 0 && twice_genus % 2 == 0 ? twice_genus / 2 : -1;
  }
  return r;
}

bool ValidationReport::manifold() const {
  return non_triangle_faces == 0 && invalid_faces == 0 && non_manifold_edges == 0 &&
         inconsistent_edges == 0 && non_manifold_vertices == 0;
}

bool ValidationReport::ok() const {
  return manifold() && degenerate_faces == 0 && non_finite_vertices == 0 &&
         isolated_vertices == 0 && faces > 0;
}

std::vector<std::string> ValidationReport::problems() const {
  std::vector<std::string> p;
  auto add = [&](int count, const std::vector<int>& ex, const char* what, const char* kind) {
    if (count > 0)
      p.push_back(std::to_string(count) + " " + what + " (" + kind + " " + list(ex, count) + ")");
  };
  if (faces == 0) p.push_back("no faces");
  add(non_finite_vertices, example_non_finite, "vertices with NaN/Inf coordinates", "vertex");
  add(non_triangle_faces, example_non_triangle, "non-triangle faces", "face");
  add(invalid_faces, example_invalid, "invalid faces (index out of range or repeated vertex)",
      "face");
  add(non_manifold_edges, example_non_manifold_edges,
      "non-manifold edges (three or more faces)", "edge at vertex");
  add(inconsistent_edges, example_inconsistent,
      "inconsistently oriented edges (neighbouring faces disagree)", "edge at vertex");
  add(non_manifold_vertices, example_non_manifold_vertices,
      "non-manifold vertices (faces form several fans)", "vertex");
  add(degenerate_faces, example_degenerate, "degenerate (near-zero-area) faces", "face");
  add(isolated_vertices, example_isolated, "isolated vertices (in no face)", "vertex");
  return p;
}

std::string ValidationReport::summary() const {
  std::ostringstream s;
  s << "vertices: " << vertices << "\nfaces: " << faces << "\nedges: " << edges
    << "\nboundary loops: " << boundary_loops << "\nconnected components: " << components
    << "\nEuler characteristic: " << euler_characteristic << "\ngenus: ";
  if (genus >= 0)
    s << genus;
  else
    s << "undefined (not manifold)";
  s << "\n";
  const auto p = problems();
  if (p.empty()) {
    s << "status: valid\n";
  } else {
    s << "problems:\n";
    for (const auto& m : p) s << "  - " << m << "\n";
  }
  return s.str();
}

void require_valid(const ValidationReport& report, const std::string& what,
                   bool allow_isolated) {
  auto join = [&](const std::vector<std::string>& msgs) {
    std::string s = what + " is not usable: ";
    for (size_t i = 0; i < msgs.size(); ++i) s += (i ? "; " : "") + msgs[i];
    return s;
  };
  if (!report.manifold()) throw TopologyError(join(report.problems()));
  if (report.faces == 0 || report.non_finite_vertices > 0 || report.degenerate_faces > 0 ||
      (!allow_isolated && report.isolated_vertices > 0))
    throw InvalidInput(join(report.problems()));
}

}  // namespace blend
