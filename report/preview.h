#pragma once
// Compact previews of meshes for the HTML report: float32 positions, uint32
// triangles and optional RGB colours, decimated by vertex clustering when a
// mesh has more triangles than the preview may hold.
//
// Vertex clustering (Rossignac & Borrel 1993): the bounding box is cut into
// cubic cells; every cell's vertices merge into one at their mean (colours
// averaged); triangles whose three vertices fall into three different cells
// stay. The cell size is the smallest of a doubling search that leaves at
// most max_faces triangles. Deterministic: clusters are numbered in vertex
// order. It keeps the shape to about a cell and may change the topology,
// which a preview can afford.
#include <cstdint>
#include <vector>

#include "libblend/core/mesh.h"
#include "render/render.h"

namespace blend::report {

struct PreviewMesh {
  std::vector<float> positions;        ///< 3 per vertex
  std::vector<std::uint32_t> indices;  ///< 3 per triangle
  std::vector<std::uint8_t> colors;    ///< 3 per vertex, or empty
  int source_vertices = 0, source_faces = 0;
  bool decimated = false;
  double cell = 0.0;  ///< cell size used (0: not decimated)
  int vertices() const { return int(positions.size() / 3); }
  int faces() const { return int(indices.size() / 3); }
};

/// The mesh as a preview of at most max_faces (≥ 1) triangles; `colors`
/// (optional) one per vertex. Throws InvalidInput on a colour count that
/// differs from the vertex count or a non-positive max_faces.
PreviewMesh make_preview(const Mesh& mesh, const std::vector<io::Rgb>* colors, int max_faces);

}  // namespace blend::report
