#pragma once
// Topological utilities on blend::Mesh: boundary loops, k-rings, connected
// components (of the whole mesh or of a vertex subset).
#include <cstdint>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

/// Boundary loops as ordered vertex indices. Each loop follows the boundary
/// halfedges (the mesh lies to the left of the walking direction for a
/// counter-clockwise oriented mesh). Loops are ordered by their smallest
/// vertex index; each loop starts at its smallest vertex index, so the
/// result is deterministic. A closed mesh has none.
std::vector<std::vector<int>> boundary_loops(const Mesh& mesh);

/// Vertices within `k` edge-hops of any seed (the seeds themselves are ring
/// 0), sorted ascending. k = 0 returns the (deduplicated) seeds. Throws
/// InvalidInput for a seed out of range or k < 0.
std::vector<int> k_ring(const Mesh& mesh, const std::vector<int>& seeds, int k);

/// Per-vertex ring distance (edge hops) from the seeds, −1 where farther
/// than k (or unreachable). k < 0 means unbounded.
std::vector<int> ring_distance(const Mesh& mesh, const std::vector<int>& seeds, int k = -1);

/// Connected components (through edges) of the whole mesh.
struct Components {
  std::vector<int> label;  ///< per vertex: component id in [0, count), −1 if excluded
  int count = 0;
  std::vector<std::vector<int>> members() const;  ///< vertex indices per component
};

/// Components of all vertices (an isolated vertex is its own component).
/// Ids are ordered by each component's smallest vertex index.
Components connected_components(const Mesh& mesh);

/// Components of the subgraph induced by the vertices with mask[i] != 0
/// (vertices outside the mask get label −1). Throws InvalidInput if
/// mask.size() != n_vertices.
Components connected_components(const Mesh& mesh, const std::vector<std::uint8_t>& mask);

}  // namespace blend
