// GCC 12 false positive inside OpenMesh: PropertyT<Vec3uc>::push_back(T())
// copies a value-initialised VectorT it believes uninitialised. Instantiated
// here by request_vertex_colors(), at the end of the translation unit, so it must
// precede every include (GCC attributes it to the standard headers).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

// OpenMesh IO must be included before any mesh type header in this
// translation unit (it registers the readers/writers and the importer and
// exporter templates); io/mesh_io.h pulls in libblend/core/mesh.h.
#include <OpenMesh/Core/IO/MeshIO.hh>

#include "io/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <span>
#include <sstream>
#include <string>
#include <system_error>

#include "io/atomic_file.h"
#include "io/mesh_formats.h"
#include "libblend/core/errors.h"

namespace blend::io {
namespace fs = std::filesystem;

namespace {

constexpr const char* kSupported = ".obj, .off, .ply, .stl";

/// OpenMesh's IO manager and log streams are process-global.
std::mutex& openmesh_io_mutex() {
  static std::mutex m;
  return m;
}

/// Silences OpenMesh's informational log ("[STLWriter] : write binary file")
/// for the lifetime of the object; errors (omerr) stay on.
class QuietOpenMeshLog {
 public:
  QuietOpenMeshLog() : was_enabled_(::omlog().is_enabled()) { ::omlog().disable(); }
  ~QuietOpenMeshLog() {
    if (was_enabled_) ::omlog().enable();
  }
  QuietOpenMeshLog(const QuietOpenMeshLog&) = delete;
  QuietOpenMeshLog& operator=(const QuietOpenMeshLog&) = delete;

 private:
  bool was_enabled_;
};

std::string read_bytes(const fs::path& path) {
  std::error_code ec;
  const std::string p = path.string();
  const auto st = fs::status(path, ec);
  if (!fs::exists(st)) throw IoError("cannot read " + p + ": file does not exist");
  if (fs::is_directory(st)) throw IoError("cannot read " + p + ": is a directory");
  if (!fs::is_regular_file(st)) throw IoError("cannot read " + p + ": not a regular file");
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw IoError("cannot read " + p + ": " + (errno ? std::strerror(errno) : "cannot open"));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError("cannot read " + p + ": read error");
  std::string data = std::move(ss).str();
  if (data.empty()) throw IoError("cannot read " + p + ": file is empty");
  return data;
}

std::string face_name(std::size_t f, std::size_t line) {
  std::string s = "face " + std::to_string(f);
  if (line > 0) s += " (line " + std::to_string(line) + ")";
  return s;
}

/// Adds the faces of a file to a mesh, applying the polygon / skip policy
/// and keeping the counts of ReadInfo.
class FaceAdder {
 public:
  FaceAdder(Mesh& mesh, const ReadOptions& options, ReadInfo& info, const std::string& file)
      : mesh_(mesh), options_(options), info_(info), file_(file) {}

  /// Adds file face `f` (vertex indices into the mesh). Returns whether all
  /// of it was added.
  bool add(std::span<const std::int64_t> idx, std::size_t f, std::size_t line) {
    ++info_.faces_in_file;
    const std::size_t n = idx.size();
    const auto nv = static_cast<std::int64_t>(mesh_.n_vertices());
    if (n < 3) return skip(f, line, "has " + std::to_string(n) + " vertices (fewer than 3)");
    for (std::size_t i = 0; i < n; ++i) {
      if (idx[i] < 0 || idx[i] >= nv) {
        return skip(f, line, "vertex index " + std::to_string(idx[i]) + " out of range [0, " +
                                 std::to_string(nv) + ")");
      }
      for (std::size_t j = 0; j < i; ++j) {
        if (idx[i] == idx[j]) return skip(f, line, "repeats vertex " + std::to_string(idx[i]));
      }
    }
    if (n > 3) {
      if (!options_.allow_polygons) {
        throw IoError(file_ + ": " + face_name(f, line) + " has " + std::to_string(n) +
                      " vertices; polygons are not allowed (ReadOptions::allow_polygons)");
      }
      ++info_.polygons;
    }
    // Fan triangulation (v0, vi, vi+1), as OpenMesh's TriMesh::add_face,
    // from v1 instead for a quad whose diagonal v0–v2 is already an edge of
    // the mesh (the fan would put a third face on it and lose the quad).
    std::size_t first = 0;
    if (n == 4) {
      const VH v0(static_cast<int>(idx[0])), v2(static_cast<int>(idx[2]));
      if (mesh_.find_halfedge(v0, v2).is_valid() || mesh_.find_halfedge(v2, v0).is_valid())
        first = 1;
    }
    bool all = true;
    std::string reason;
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const VH a(static_cast<int>(idx[first])), b(static_cast<int>(idx[(first + i) % n])),
          c(static_cast<int>(idx[(first + i + 1) % n]));
      if (!add_triangle(a, b, c, reason)) all = false;
    }
    if (!all) return skip(f, line, reason);
    return true;
  }

 private:
  /// Mirrors the checks of OpenMesh's PolyConnectivity::add_face so that
  /// the reason is known and OpenMesh prints nothing in the common cases.
  bool add_triangle(VH a, VH b, VH c, std::string& reason) {
    const VH v[3] = {a, b, c};
    for (int i = 0; i < 3; ++i) {
      if (!mesh_.is_boundary(v[i])) {
        reason = "complex vertex " + std::to_string(v[i].idx()) +
                 " (non-manifold: vertex already surrounded by faces)";
        return false;
      }
    }
    for (int i = 0; i < 3; ++i) {
      const HH h = mesh_.find_halfedge(v[i], v[(i + 1) % 3]);
      if (h.is_valid() && !mesh_.is_boundary(h)) {
        reason = "complex edge " + std::to_string(v[i].idx()) + "-" +
                 std::to_string(v[(i + 1) % 3].idx()) +
                 " (non-manifold edge or inconsistent orientation)";
        return false;
      }
    }
    if (!mesh_.add_face(a, b, c).is_valid()) {
      reason = "rejected by OpenMesh (patch re-linking failed)";
      return false;
    }
    return true;
  }

  bool skip(std::size_t f, std::size_t line, const std::string& why) {
    const std::string what = face_name(f, line) + ": " + why;
    if (!options_.allow_skipped_faces) {
      throw IoError(file_ + ": " + what + " (ReadOptions::allow_skipped_faces)");
    }
    if (info_.skipped_faces++ == 0) info_.first_skip_reason = what;
    return false;
  }

  Mesh& mesh_;
  const ReadOptions& options_;
  ReadInfo& info_;
  const std::string& file_;
};

/// OpenMesh importer that routes faces through FaceAdder (STL).
class CountingImporter : public OpenMesh::IO::ImporterT<Mesh> {
 public:
  CountingImporter(Mesh& mesh, FaceAdder& adder) : ImporterT<Mesh>(mesh), mesh_(mesh), adder_(adder) {}

  OpenMesh::FaceHandle add_face(const VHandles& vh) override {
    std::vector<std::int64_t> idx(vh.size());
    for (std::size_t i = 0; i < vh.size(); ++i) idx[i] = vh[i].idx();
    const std::size_t before = mesh_.n_faces();
    if (adder_.add(idx, calls_++, 0)) ++accepted_;
    return mesh_.n_faces() > before ? FH(static_cast<int>(before)) : FH();
  }

  std::size_t calls() const { return calls_; }
  std::size_t accepted() const { return accepted_; }

 private:
  Mesh& mesh_;
  FaceAdder& adder_;
  std::size_t calls_ = 0;
  std::size_t accepted_ = 0;
};

void finish_info(const Mesh& mesh, ReadInfo& info, const std::string& file) {
  if (mesh.n_vertices() == 0) throw IoError(file + ": contains no vertices");
  if (mesh.n_faces() == 0) {
    std::string msg = file + ": contains no faces";
    if (info.faces_in_file > 0) {
      msg += " (all " + std::to_string(info.faces_in_file) + " skipped; first: " +
             info.first_skip_reason + ")";
    }
    throw IoError(msg);
  }
  info.vertices = mesh.n_vertices();
  info.faces = mesh.n_faces();
  info.isolated_vertices = 0;
  for (auto v : mesh.vertices()) {
    if (mesh.is_isolated(v)) ++info.isolated_vertices;
  }
  info.has_colors = mesh.has_vertex_colors();
}

Mesh build_mesh(const detail::RawMesh& raw, const ReadOptions& options, ReadInfo& info,
                const std::string& file) {
  const std::size_t nv = raw.n_vertices();
  if (nv == 0) throw IoError(file + ": contains no vertices");
  for (std::size_t i = 0; i < nv; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(raw.xyz[3 * i + static_cast<std::size_t>(k)])) {
        throw IoError(file + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
      }
    }
  }
  if (nv > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    throw IoError(file + ": too many vertices for OpenMesh");
  }
  Mesh mesh;
  mesh.reserve(nv, nv + raw.n_faces() * 3 / 2, raw.n_faces());
  for (std::size_t i = 0; i < nv; ++i) {
    mesh.add_vertex(Mesh::Point(raw.xyz[3 * i], raw.xyz[3 * i + 1], raw.xyz[3 * i + 2]));
  }
  if (!raw.rgb.empty()) {
    mesh.request_vertex_colors();
    for (std::size_t i = 0; i < nv; ++i) {
      mesh.set_color(VH(static_cast<int>(i)),
                     Mesh::Color(raw.rgb[3 * i], raw.rgb[3 * i + 1], raw.rgb[3 * i + 2]));
    }
  }
  FaceAdder adder(mesh, options, info, file);
  for (std::size_t f = 0; f < raw.n_faces(); ++f) {
    const std::span<const std::int64_t> idx(raw.corners.data() + raw.face_start[f],
                                            raw.face_start[f + 1] - raw.face_start[f]);
    adder.add(idx, f, raw.face_line.empty() ? 0 : raw.face_line[f]);
  }
  return mesh;
}

/// Faces declared in an STL file (binary: header count; ASCII: "facet"
/// records), and whether it is binary by the same size test OpenMesh uses.
std::pair<std::size_t, bool> stl_face_count(const std::string& data) {
  if (data.size() >= 84) {
    std::uint32_t n;
    std::memcpy(&n, data.data() + 80, 4);
    if (84 + 50ull * n == data.size()) return {n, true};
  }
  std::size_t count = 0, pos = 0;
  while (pos < data.size()) {
    std::size_t e = data.find('\n', pos);
    if (e == std::string::npos) e = data.size();
    std::size_t b = pos;
    while (b < e && std::isspace(static_cast<unsigned char>(data[b]))) ++b;
    if (data.compare(b, 5, "facet") == 0 &&
        (b + 5 == e || std::isspace(static_cast<unsigned char>(data[b + 5])))) {
      ++count;
    }
    pos = e + 1;
  }
  return {count, false};
}

Mesh read_stl(const fs::path& path, const std::string& data, const ReadOptions& options,
              ReadInfo& info) {
  const std::string file = path.string();
  const auto [declared, binary] = stl_face_count(data);
  if (!binary && data.compare(0, 5, "solid") != 0) {
    throw IoError(file + ": not an STL file (no 'solid' header and not a binary STL)");
  }
  info.binary = binary;
  Mesh mesh;
  FaceAdder adder(mesh, options, info, file);
  CountingImporter importer(mesh, adder);
  bool ok;
  {
    std::lock_guard lock(openmesh_io_mutex());
    QuietOpenMeshLog quiet;
    OpenMesh::IO::Options opt;
    if (binary) opt += OpenMesh::IO::Options::Binary;
    ok = OpenMesh::IO::IOManager().read(path.string(), importer, opt);
  }
  if (!ok) throw IoError(file + ": OpenMesh cannot read it as STL");
  // Faces the OpenMesh reader dropped before reaching the importer
  // (degenerate after merging vertices).
  if (declared > importer.calls()) {
    const std::size_t dropped = declared - importer.calls();
    if (!options.allow_skipped_faces) {
      throw IoError(file + ": " + std::to_string(dropped) +
                    " degenerate faces dropped by the STL reader (ReadOptions::allow_skipped_faces)");
    }
    if (info.skipped_faces == 0) {
      info.first_skip_reason = std::to_string(dropped) +
                               " degenerate face(s) dropped by the STL reader (coincident vertices)";
    }
    info.skipped_faces += dropped;
    info.faces_in_file += dropped;
  }
  for (auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
      throw IoError(file + ": vertex " + std::to_string(v.idx()) + " has a non-finite coordinate");
    }
  }
  return mesh;
}

bool valid_scalar_name(const std::string& s) {
  if (s.empty()) return false;
  for (const char* reserved : {"x", "y", "z", "red", "green", "blue", "alpha"}) {
    if (s == reserved) return false;
  }
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

std::string fmt_point(const Mesh::Point& p) {
  std::ostringstream s;
  s << "(" << p[0] << ", " << p[1] << ", " << p[2] << ")";
  return s.str();
}

detail::ExportMesh export_mesh(const Mesh& mesh, const WriteOptions& options,
                               const std::string& file, bool with_colors) {
  detail::ExportMesh m;
  const bool vstatus = mesh.has_vertex_status();
  const bool fstatus = mesh.has_face_status();
  std::vector<int> map(mesh.n_vertices(), -1);
  m.xyz.reserve(mesh.n_vertices() * 3);
  const bool colors = with_colors && options.colors && mesh.has_vertex_colors();
  const bool scalar = options.scalar != nullptr;
  int next = 0;
  for (auto v : mesh.all_vertices()) {
    if (vstatus && mesh.status(v).deleted()) continue;
    const auto& p = mesh.point(v);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
      throw InvalidInput("refusing to write " + file + ": vertex " + std::to_string(v.idx()) +
                         " has a non-finite coordinate " + fmt_point(p));
    }
    map[static_cast<std::size_t>(v.idx())] = next++;
    m.xyz.insert(m.xyz.end(), {p[0], p[1], p[2]});
    if (colors) {
      const auto& c = mesh.color(v);
      m.rgb.insert(m.rgb.end(), {c[0], c[1], c[2]});
    }
    if (scalar) {
      const double s = (*options.scalar)[static_cast<std::size_t>(v.idx())];
      if (!std::isfinite(s)) {
        throw InvalidInput("refusing to write " + file + ": scalar '" + options.scalar_name +
                           "' is not finite at vertex " + std::to_string(v.idx()));
      }
      m.scalar.push_back(s);
    }
  }
  if (next == 0) throw InvalidInput("refusing to write " + file + ": mesh has no vertices");
  m.tris.reserve(mesh.n_faces() * 3);
  for (auto f : mesh.all_faces()) {
    if (fstatus && mesh.status(f).deleted()) continue;
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      const int i = map[static_cast<std::size_t>(v.idx())];
      if (i < 0 || k == 3) {
        throw InvalidInput("refusing to write " + file + ": face " + std::to_string(f.idx()) +
                           (i < 0 ? " uses a deleted vertex" : " is not a triangle"));
      }
      m.tris.push_back(i);
      ++k;
    }
    if (k != 3) {
      throw InvalidInput("refusing to write " + file + ": face " + std::to_string(f.idx()) +
                         " is not a triangle");
    }
  }
  if (m.tris.empty()) throw InvalidInput("refusing to write " + file + ": mesh has no faces");
  m.scalar_name = options.scalar_name;
  return m;
}

}  // namespace

MeshFormat mesh_format(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".off") return MeshFormat::Off;
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".stl") return MeshFormat::Stl;
  throw IoError(path.string() + ": unsupported mesh file extension '" + ext +
                "' (supported: " + kSupported + ")");
}

const char* format_name(MeshFormat format) {
  switch (format) {
    case MeshFormat::Obj: return "obj";
    case MeshFormat::Off: return "off";
    case MeshFormat::Ply: return "ply";
    case MeshFormat::Stl: return "stl";
  }
  return "?";
}

Mesh read_mesh(const fs::path& path, const ReadOptions& options, ReadInfo* info_out) {
  const MeshFormat format = mesh_format(path);
  const std::string file = path.string();
  const std::string data = read_bytes(path);
  ReadInfo info;
  info.format = format;
  Mesh mesh;
  if (format == MeshFormat::Stl) {
    mesh = read_stl(path, data, options, info);
  } else {
    detail::RawMesh raw;
    switch (format) {
      case MeshFormat::Obj: raw = detail::parse_obj(data, file, options.read_colors); break;
      case MeshFormat::Off: raw = detail::parse_off(data, file, options.read_colors); break;
      default: raw = detail::parse_ply(data, file, options.read_colors, nullptr, true); break;
    }
    info.binary = raw.binary;
    info.vertex_properties = raw.vertex_properties;
    mesh = build_mesh(raw, options, info, file);
  }
  finish_info(mesh, info, file);
  if (info_out) *info_out = std::move(info);
  return mesh;
}

void write_mesh(const Mesh& mesh, const fs::path& path, const WriteOptions& options) {
  const MeshFormat format = mesh_format(path);
  const std::string file = path.string();
  if (options.precision < 0 || options.precision > 17) {
    throw InvalidInput("WriteOptions::precision must be in 0..17, got " +
                       std::to_string(options.precision));
  }
  if (options.scalar) {
    if (format != MeshFormat::Ply) {
      throw InvalidInput("cannot write " + file +
                         ": per-vertex scalars are only supported in PLY files");
    }
    if (options.scalar->size() != mesh.n_vertices()) {
      throw InvalidInput("cannot write " + file + ": scalar '" + options.scalar_name + "' has " +
                         std::to_string(options.scalar->size()) + " values for " +
                         std::to_string(mesh.n_vertices()) + " vertices");
    }
    if (!valid_scalar_name(options.scalar_name)) {
      throw InvalidInput("cannot write " + file + ": invalid PLY property name '" +
                         options.scalar_name +
                         "' (letters, digits, _ - . only; not x y z red green blue alpha)");
    }
  }
  // Validates everything (NaN, empty, deleted) before touching the disk.
  detail::ExportMesh m = export_mesh(mesh, options, file, format != MeshFormat::Stl);

  switch (format) {
    case MeshFormat::Obj:
      write_stream_atomic(path, [&](std::ostream& out) { detail::write_obj(out, m, options.precision); });
      return;
    case MeshFormat::Off:
      write_stream_atomic(path, [&](std::ostream& out) { detail::write_off(out, m, options.precision); });
      return;
    case MeshFormat::Ply:
      write_stream_atomic(path, [&](std::ostream& out) {
        detail::write_ply(out, m, options.binary, options.precision);
      });
      return;
    case MeshFormat::Stl: break;
  }

  // STL through OpenMesh (float32 by definition), from a copy without
  // deleted elements when there are any.
  bool has_deleted = false;
  if (mesh.has_vertex_status()) {
    for (auto v : mesh.all_vertices()) has_deleted |= mesh.status(v).deleted();
  }
  if (mesh.has_face_status()) {
    for (auto f : mesh.all_faces()) has_deleted |= mesh.status(f).deleted();
  }
  Mesh clean;
  if (has_deleted) {
    clean = mesh;
    clean.garbage_collection();
  }
  const Mesh& src = has_deleted ? clean : mesh;
  write_file_atomic(path, [&](const fs::path& tmp) {
    OpenMesh::IO::Options opt;
    if (options.binary) opt += OpenMesh::IO::Options::Binary;
    const std::streamsize precision = std::max(options.precision, 9);
    bool ok;
    {
      std::lock_guard lock(openmesh_io_mutex());
      QuietOpenMeshLog quiet;
      ok = OpenMesh::IO::write_mesh(src, tmp.string(), opt, precision);
    }
    if (!ok) throw IoError("cannot write " + file + ": OpenMesh's STL writer failed");
  });
}

std::optional<std::vector<double>> read_vertex_scalar(const fs::path& path,
                                                      const std::string& name) {
  if (mesh_format(path) != MeshFormat::Ply) {
    throw IoError(path.string() + ": per-vertex scalars can only be read from PLY files");
  }
  const std::string data = read_bytes(path);
  detail::RawMesh raw = detail::parse_ply(data, path.string(), false, &name, false);
  return std::move(raw.scalar);
}

}  // namespace blend::io
