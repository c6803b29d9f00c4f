#pragma once
// Mesh validation: everything a pipeline stage needs to know before it
// trusts a mesh, reported in one message per problem.
//
// validate() works on a face *soup* (positions + polygon index lists), so it
// also sees what a half-edge structure cannot hold: non-triangle faces,
// non-manifold edges (three or more faces on one edge), non-manifold
// (bow-tie) vertices and inconsistently oriented neighbours. The Mesh
// overload validates a mesh already built (which OpenMesh guarantees to be
// free of non-manifold edges) with the same checks.
#include <string>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend {

struct ValidationOptions {
  /// A face is degenerate when its area is below
  /// degenerate_area_ratio · (longest edge)² (scale-free; catches zero-area
  /// and collinear triangles). Equilateral triangles have ratio ≈ 0.433.
  double degenerate_area_ratio = 1e-10;
  /// At most this many example indices are kept per problem.
  int max_examples = 10;
};

struct ValidationReport {
  int vertices = 0;  ///< all vertices, isolated included
  int faces = 0;
  int edges = 0;  ///< unique undirected edges

  int non_triangle_faces = 0;
  int invalid_faces = 0;  ///< index out of range or repeated vertex in a face
  int non_manifold_edges = 0;       ///< edges with three or more incident faces
  int inconsistent_edges = 0;       ///< two faces traverse the edge in the same direction
  int non_manifold_vertices = 0;    ///< incident faces form more than one fan
  int degenerate_faces = 0;
  int non_finite_vertices = 0;      ///< NaN or Inf coordinates
  int isolated_vertices = 0;        ///< referenced by no face
  int boundary_loops = 0;
  int components = 0;               ///< connected components of faces (isolated vertices excluded)
  int euler_characteristic = 0;     ///< V − E + F over referenced vertices
  /// Total genus Σ g_c from χ = Σ (2 − 2 g_c − b_c); valid only when
  /// manifold() (−1 otherwise).
  int genus = -1;

  /// Examples (first few indices) per problem, for messages.
  std::vector<int> example_non_triangle, example_invalid, example_non_manifold_edges,
      example_inconsistent, example_non_manifold_vertices, example_degenerate,
      example_non_finite, example_isolated;

  /// A manifold, consistently oriented triangle mesh (degenerate faces,
  /// isolated vertices and boundaries allowed).
  bool manifold() const;
  /// No problem at all: manifold(), finite, no degenerate faces, no isolated
  /// vertices.
  bool ok() const;
  /// One human-readable message per problem found (empty when ok()).
  std::vector<std::string> problems() const;
  /// Multi-line summary: counts, topology, then problems.
  std::string summary() const;
};

/// Validates a face soup: V is n×3, faces are vertex-index lists of any size.
ValidationReport validate(const Eigen::Ref<const MatX3>& V,
                          const std::vector<std::vector<int>>& faces,
                          const ValidationOptions& options = {});

/// Validates a built mesh.
ValidationReport validate(const Mesh& mesh, const ValidationOptions& options = {});

/// Throws InvalidInput (non-finite coordinates, degenerate faces) or
/// TopologyError (non-manifold, inconsistent orientation, non-triangles)
/// with the report's messages, prefixed by `what` (e.g. "patch"), unless the
/// report is free of those problems. Isolated vertices are allowed unless
/// `allow_isolated` is false.
void require_valid(const ValidationReport& report, const std::string& what,
                   bool allow_isolated = true);

}  // namespace blend
