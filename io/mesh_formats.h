#pragma once
// Internal to io/mesh_io.cpp: libblend's own double-precision OBJ / OFF / PLY
// parsers and writers (OpenMesh 9's go through float). Not a public API;
// use io/mesh_io.h.
//
// Parsers turn the bytes of a file into a RawMesh (positions, optional
// colours, polygon index lists) without building connectivity; they throw
// IoError "<file>:<line>: <reason>" (ASCII) or "<file>: <reason>" on
// malformed or truncated input. Index validity is not checked here (out of
// range indices are kept, -1 marks an unusable OBJ index): the mesh builder
// in mesh_io.cpp decides which faces to skip.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace blend::io::detail {

struct RawMesh {
  std::vector<double> xyz;               ///< 3 per vertex
  std::vector<std::uint8_t> rgb;         ///< 3 per vertex, or empty
  std::vector<std::int64_t> corners;     ///< face vertex indices, concatenated
  std::vector<std::size_t> face_start{0};  ///< face f: corners[face_start[f] .. face_start[f+1])
  std::vector<std::size_t> face_line;    ///< source line of each face (ASCII) or empty
  bool binary = false;
  std::vector<std::string> vertex_properties;  ///< PLY: extra vertex properties
  std::optional<std::vector<double>> scalar;   ///< PLY: the requested property

  std::size_t n_vertices() const { return xyz.size() / 3; }
  std::size_t n_faces() const { return face_start.size() - 1; }
};

RawMesh parse_obj(std::string_view text, const std::string& file, bool read_colors);
RawMesh parse_off(std::string_view text, const std::string& file, bool read_colors);
/// `scalar_name` (may be null): vertex property to extract into RawMesh::scalar.
/// `need_faces` false: faces are parsed (to validate) but not stored.
RawMesh parse_ply(std::string_view data, const std::string& file, bool read_colors,
                  const std::string* scalar_name, bool need_faces);

/// What the writers get: the mesh with deleted elements removed.
struct ExportMesh {
  std::vector<double> xyz;
  std::vector<std::uint8_t> rgb;    ///< empty: no colours
  std::vector<int> tris;            ///< 3 per face
  std::vector<double> scalar;       ///< empty: none
  std::string scalar_name;
  std::size_t n_vertices() const { return xyz.size() / 3; }
  std::size_t n_faces() const { return tris.size() / 3; }
};

void write_obj(std::ostream& out, const ExportMesh& m, int precision);
void write_off(std::ostream& out, const ExportMesh& m, int precision);
void write_ply(std::ostream& out, const ExportMesh& m, bool binary, int precision);

}  // namespace blend::io::detail
