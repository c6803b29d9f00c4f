#pragma once
// Local refinement by longest-edge midpoint bisection: every edge of a
// selected face that is longer than max_edge is split at its midpoint,
// longest first (with longest-edge propagation into the neighbours), until
// no selected face has such an edge. The two faces an
// edge split cuts become four; the new faces are handed to the caller
// (on_split), which keeps its per-vertex and per-face data in step and may
// change what is selected. Splits keep the mesh manifold, a closed mesh
// closed, and the Euler characteristic; existing vertices and faces keep
// their indices, new ones come after them.
//
// Used by merge/morph (the base under a blended patch) and maps/displacement
// (the base under a displacement map), so that detail finer than the base's
// triangles is represented by base vertices.
#include <functional>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

/// One midpoint split, reported after it is done.
struct EdgeSplit {
  VH vertex;             ///< the new vertex (at the edge's midpoint)
  VH a, b;               ///< the split edge's end points
  FH faces[2];           ///< the faces on either side before the split (invalid on a boundary)
  VH opposite[2];        ///< the vertex of faces[k] opposite the edge (invalid with it)
  std::vector<FH> around;    ///< every face around the new vertex after the split
  std::vector<int> side;     ///< for each face in `around`, 0 or 1: which of `faces` it came from
};

struct BisectResult {
  int vertices_added = 0;
  /// The split that would have exceeded max_added_vertices was not made.
  bool limit_reached = false;
};

/// Splits the edges longer than max_edge (> 0) of the faces for which
/// selected(f) holds, longest first; an edge is split when either of its
/// faces is selected. Before an edge is split, a neighbouring face whose
/// longest edge is another, longer one has that edge split first (Rivara's
/// longest-edge propagation, recursively, in selected faces or not), so that
/// every split cuts a face across its longest edge and no sliver is left at
/// the border of the refined part. At most max_added_vertices (≥ 0) splits;
/// on_split (may be empty) runs after each one. InvalidInput on a max_edge
/// that is not positive and finite or a negative cap.
BisectResult bisect_long_edges(Mesh& mesh, double max_edge, int max_added_vertices,
                               const std::function<bool(FH)>& selected,
                               const std::function<void(const EdgeSplit&)>& on_split = {});

}  // namespace blend
