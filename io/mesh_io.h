#pragma once
// Mesh files: OBJ, OFF, PLY (ASCII / binary), STL (ASCII / binary).
//
// Formats are chosen from the file extension, case-insensitively:
// .obj .off .ply .stl. Anything else is an IoError listing these.
//
// Precision. blend::Mesh stores doubles, but OpenMesh 9's OBJ/OFF/PLY
// readers and writers go through float (Vec3f) and lose ~1e-8 relative
// precision. OBJ, OFF and PLY are therefore read and written by libblend's
// own code (io/mesh_formats.h) and round-trip positions EXACTLY (ASCII:
// shortest round-trip decimal, PLY binary: float64). STL stores float32 by
// definition and goes through OpenMesh's STL reader/writer: positions are
// rounded to float, and the reader merges vertices with bit-identical float
// positions, so a closed mesh written as STL reads back with its original
// vertex and face counts (provided no two vertices coincide in float).
//
// Reading (read_mesh):
//   * IoError naming the file: missing, not a regular file, unreadable,
//     empty (0 bytes), not parseable in the format of its extension (with
//     the line for ASCII formats), truncated, unsupported extension, no
//     vertices ("contains no vertices"), no faces ("contains no faces"),
//     a non-finite coordinate.
//   * Polygons (faces with > 3 vertices) are fan-triangulated (v0,vi,vi+1),
//     like OpenMesh does; ReadInfo::polygons counts them. With
//     ReadOptions::allow_polygons = false the first polygon throws IoError
//     naming its face index (0-based, file order) and its vertex count.
//   * Faces that cannot be added are SKIPPED and counted in
//     ReadInfo::skipped_faces, with the first reason in
//     ReadInfo::first_skip_reason: fewer than 3 vertices, a vertex index out
//     of range, a repeated vertex, or a face OpenMesh's add_face rejects
//     (complex edge / complex vertex, i.e. non-manifold or inconsistently
//     oriented). Note that plain OpenMesh read_mesh instead adds rejected
//     faces detached with duplicated vertices; libblend skips them so that
//     the vertex count and order always match the file. A polygon counts as
//     skipped if any of its fan triangles was rejected (the others stay).
//     Callers should warn when skipped_faces > 0; with
//     ReadOptions::allow_skipped_faces = false the read throws instead.
//     For STL, faces the OpenMesh reader drops itself (degenerate after
//     vertex merging) are counted too (faces_in_file - accepted faces).
//   * Vertices not used by any face are kept (ReadInfo::isolated_vertices).
//   * Vertex colours are read when present (PLY red/green/blue as uchar or
//     float in [0,1]; COFF r g b as 0..255 integers or [0,1] floats; OBJ
//     "v x y z r g b" with floats in [0,1], only if every vertex has them)
//     and stored with mesh.request_vertex_colors(); otherwise the mesh has
//     no colour property. Normals, texture coordinates, face colours and
//     materials are ignored.
//
// Writing (write_mesh):
//   * Atomic (io/atomic_file.h): the target is replaced only when the whole
//     file has been written; the parent directory must exist.
//   * InvalidInput, and nothing is written, when a coordinate is NaN/Inf,
//     the mesh has no vertices or no faces, or the scalar is malformed.
//   * Deleted (not garbage-collected) vertices and faces are not written;
//     vertices are renumbered in order.
//   * Colours are written when the mesh has vertex colours and
//     WriteOptions::colors is true: PLY (uchar red green blue), OFF (COFF,
//     integers 0..255), OBJ (the common "v x y z r g b" extension, c/255 —
//     round-trips exactly). STL never stores colours.
//   * A per-vertex scalar (WriteOptions::scalar / scalar_name) is PLY only
//     (InvalidInput for other formats), stored as a `double` vertex property
//     (exact round trip in ASCII and binary), read back with
//     read_vertex_scalar. It must have one finite value per vertex
//     (mesh.n_vertices(), including deleted ones, which are skipped).
//   * WriteOptions::binary (default true) selects binary little-endian PLY
//     and binary STL; OBJ and OFF are always ASCII.
//   * WriteOptions::precision: 0 (default) writes the shortest decimal that
//     reads back as the identical double; 1..17 significant digits
//     otherwise (17 also round-trips exactly). Ignored by binary formats.
//     For ASCII STL the float values are written with max(precision, 9)
//     digits, which round-trips float exactly.
//
// Thread safety: reading and writing OBJ/OFF/PLY is reentrant; STL goes
// through OpenMesh's global IO manager and is serialised by a mutex.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend::io {

enum class MeshFormat { Obj, Off, Ply, Stl };

/// Format from the extension (case-insensitive); IoError listing the
/// supported extensions otherwise.
MeshFormat mesh_format(const std::filesystem::path& path);

/// "obj", "off", "ply", "stl".
const char* format_name(MeshFormat format);

struct ReadOptions {
  /// Fan-triangulate faces with more than 3 vertices (counted in
  /// ReadInfo::polygons); false: the first one throws IoError.
  bool allow_polygons = true;
  /// Skip faces that cannot be added (counted in ReadInfo::skipped_faces);
  /// false: the first one throws IoError with the reason.
  bool allow_skipped_faces = true;
  /// Read vertex colours when the file has them.
  bool read_colors = true;
};

/// What happened while reading; all counts refer to the file as read.
struct ReadInfo {
  MeshFormat format = MeshFormat::Obj;
  bool binary = false;              ///< binary PLY / STL
  std::size_t vertices = 0;         ///< vertices in the mesh (= in the file)
  std::size_t faces = 0;            ///< triangles in the mesh
  std::size_t faces_in_file = 0;    ///< face records in the file
  std::size_t polygons = 0;         ///< faces with > 3 vertices, triangulated
  std::size_t skipped_faces = 0;    ///< faces not (fully) added, see header
  std::string first_skip_reason;    ///< e.g. "face 17: complex edge"; empty if none
  std::size_t isolated_vertices = 0;  ///< vertices used by no face
  bool has_colors = false;          ///< vertex colours were read
  /// PLY only: names of the vertex properties other than x y z and the
  /// colour channels (candidates for read_vertex_scalar).
  std::vector<std::string> vertex_properties;
};

/// Reads a triangle mesh; see the header comment for the contract. `info`,
/// when given, is filled on success.
Mesh read_mesh(const std::filesystem::path& path, const ReadOptions& options = {},
               ReadInfo* info = nullptr);

struct WriteOptions {
  /// Binary PLY (little-endian) / binary STL. OBJ, OFF: ignored (ASCII).
  bool binary = true;
  /// 0: shortest round-trip decimal; 1..17: significant digits (ASCII only).
  int precision = 0;
  /// Write vertex colours when the mesh has them (PLY, OFF, OBJ).
  bool colors = true;
  /// Per-vertex scalar written as PLY vertex property `scalar_name` (double).
  std::string scalar_name = "scalar";
  const std::vector<double>* scalar = nullptr;
};

/// Writes `mesh` atomically in the format of the extension.
void write_mesh(const Mesh& mesh, const std::filesystem::path& path,
                const WriteOptions& options = {});

/// The vertex property `name` of a PLY file (any numeric type, converted to
/// double), one value per vertex in file order; std::nullopt when the file
/// has no such vertex property. IoError when the file cannot be read as PLY
/// (including a non-.ply extension) or the property is a list.
std::optional<std::vector<double>> read_vertex_scalar(const std::filesystem::path& path,
                                                      const std::string& name);

}  // namespace blend::io
