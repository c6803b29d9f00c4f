// Tests of the IO layer: atomic writes, mesh files, JSON, SHA-256.
//
// OpenMesh IO comes first (it must precede the mesh type header in a
// translation unit); it is used here to check interoperability with
// OpenMesh's own readers and writers.
#include <OpenMesh/Core/IO/MeshIO.hh>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "io/atomic_file.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "io/sha256.h"
#include "libblend/core/errors.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using namespace blend;
using namespace blend::io;

namespace {

/// A fresh directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("libblend-io-") + (info ? info->name() : "x") + "-" +
                       std::to_string(::getpid()) + "-" + std::to_string(counter++);
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    path_ = fs::temp_directory_path() / name;
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  /// Names of all entries (hidden ones included).
  std::set<std::string> entries() const {
    std::set<std::string> s;
    for (const auto& e : fs::directory_iterator(path_)) s.insert(e.path().filename().string());
    return s;
  }

 private:
  fs::path path_;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out << s;
}

/// Icosphere with coordinates that no float and no short decimal represent.
Mesh awkward_mesh() {
  Mesh m = test::icosphere(2);
  for (auto v : m.vertices()) {
    auto& p = m.point(v);
    p = p * (1.0 / 3.0) + Mesh::Point(std::numbers::pi * 1e-3, -1e-7 / 7.0, 12345.678901234567);
  }
  return m;
}

std::vector<std::array<int, 3>> face_list(const Mesh& m) {
  std::vector<std::array<int, 3>> f;
  for (auto fh : m.faces()) {
    std::array<int, 3> t{};
    int k = 0;
    for (auto v : m.fv_range(fh)) t[static_cast<std::size_t>(k++)] = v.idx();
    f.push_back(t);
  }
  return f;
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// ---- atomic_file ------------------------------------------------------------

TEST(AtomicFile, WritesAndReplacesText) {
  TempDir dir;
  const fs::path p = dir / "a.txt";
  write_text_atomic(p, "first");
  EXPECT_EQ(slurp(p), "first");
  write_text_atomic(p, std::string("sec\0ond", 7));
  EXPECT_EQ(slurp(p), std::string("sec\0ond", 7));
  EXPECT_EQ(dir.entries(), std::set<std::string>{"a.txt"});
}

TEST(AtomicFile, TempFileIsInSameDirectoryAndKeepsExtension) {
  TempDir dir;
  const fs::path p = dir / "mesh.stl";
  fs::path seen;
  write_file_atomic(p, [&](const fs::path& tmp) {
    seen = tmp;
    EXPECT_TRUE(fs::exists(tmp));  // reserved before the writer runs
    spit(tmp, "x");
  });
  EXPECT_EQ(seen.parent_path(), dir.path());
  EXPECT_EQ(seen.extension(), ".stl");
  EXPECT_NE(seen.filename(), p.filename());
  EXPECT_TRUE(seen.filename().string().starts_with("mesh.stl.tmp-"));
  EXPECT_FALSE(fs::exists(seen));
  EXPECT_EQ(slurp(p), "x");
}

TEST(AtomicFile, FailedWriterLeavesOldFileIntactAndNoTemp) {
  TempDir dir;
  const fs::path p = dir / "keep.txt";
  write_text_atomic(p, "old content");
  EXPECT_THROW(write_file_atomic(p,
                                 [&](const fs::path& tmp) {
                                   spit(tmp, "half of the new cont");
                                   throw std::runtime_error("disk on fire");
                                 }),
               IoError);
  EXPECT_EQ(slurp(p), "old content");
  EXPECT_EQ(dir.entries(), std::set<std::string>{"keep.txt"});

  // The message names the target and the writer's reason.
  const std::string msg = error_of([&] {
    write_stream_atomic(p, [](std::ostream& out) {
      out << "partial";
      throw std::runtime_error("disk on fire");
    });
  });
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("disk on fire"), std::string::npos) << msg;
  EXPECT_EQ(slurp(p), "old content");
  EXPECT_EQ(dir.entries(), std::set<std::string>{"keep.txt"});
}

TEST(AtomicFile, BlendErrorsFromWriterKeepTheirType) {
  TempDir dir;
  EXPECT_THROW(write_file_atomic(dir / "x.txt",
                                 [](const fs::path&) { throw InvalidInput("bad data"); }),
               InvalidInput);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(AtomicFile, MissingParentDirectoryIsAnError) {
  TempDir dir;
  const fs::path p = dir / "no" / "such" / "dir" / "f.txt";
  const std::string msg = error_of([&] { write_text_atomic(p, "x"); });
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(dir / "no"));
  EXPECT_THROW(write_text_atomic(p, "x"), IoError);
}

TEST(AtomicFile, TargetIsADirectoryFailsCleanly) {
  TempDir dir;
  fs::create_directory(dir / "sub");
  fs::create_directory(dir / "sub" / "inner");  // non-empty: rename cannot replace it
  EXPECT_THROW(write_text_atomic(dir / "sub", "x"), IoError);
  EXPECT_EQ(dir.entries(), std::set<std::string>{"sub"});
  EXPECT_TRUE(fs::is_directory(dir / "sub"));
}

TEST(AtomicFile, KeepsPermissionsOfReplacedFile) {
  TempDir dir;
  const fs::path p = dir / "script.sh";
  write_text_atomic(p, "v1");
  ASSERT_EQ(::chmod(p.c_str(), 0750), 0);
  write_text_atomic(p, "v2");
  struct stat st{};
  ASSERT_EQ(::stat(p.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0750u);
  EXPECT_EQ(slurp(p), "v2");
}

TEST(AtomicFile, ConcurrentWritersNeverInterleave) {
  TempDir dir;
  const fs::path p = dir / "race.txt";
  std::vector<std::string> contents;
  for (int t = 0; t < 8; ++t) contents.push_back(std::string(200000, static_cast<char>('a' + t)));
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < 5; ++k) write_text_atomic(p, contents[static_cast<std::size_t>(t)]);
    });
  }
  for (auto& th : threads) th.join();
  const std::string got = slurp(p);
  EXPECT_NE(std::find(contents.begin(), contents.end(), got), contents.end());
  EXPECT_EQ(dir.entries(), std::set<std::string>{"race.txt"});
}

// ---- mesh_io: round trips ------------------------------------------------------

struct RoundTripCase {
  std::string ext;
  bool binary;
  bool exact;  // double-exact positions and identical connectivity
};

class MeshRoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(MeshRoundTrip, PositionsAndConnectivity) {
  const auto& c = GetParam();
  TempDir dir;
  const fs::path p = dir / ("m" + c.ext);
  const Mesh m = awkward_mesh();
  WriteOptions wo;
  wo.binary = c.binary;
  write_mesh(m, p, wo);
  EXPECT_EQ(dir.entries(), std::set<std::string>{p.filename().string()});

  ReadInfo info;
  const Mesh r = read_mesh(p, {}, &info);
  ASSERT_EQ(r.n_vertices(), m.n_vertices());
  ASSERT_EQ(r.n_faces(), m.n_faces());
  EXPECT_EQ(info.vertices, m.n_vertices());
  EXPECT_EQ(info.faces, m.n_faces());
  EXPECT_EQ(info.faces_in_file, m.n_faces());
  EXPECT_EQ(info.skipped_faces, 0u);
  EXPECT_EQ(info.polygons, 0u);
  EXPECT_EQ(info.isolated_vertices, 0u);
  EXPECT_FALSE(info.has_colors);
  EXPECT_FALSE(r.has_vertex_colors());
  std::string lower = c.ext;
  for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  const bool binary_format = c.binary && (lower == ".ply" || lower == ".stl");
  EXPECT_EQ(info.binary, binary_format);

  if (c.exact) {
    for (auto v : m.vertices()) {
      const auto& a = m.point(v);
      const auto& b = r.point(VH(v.idx()));
      for (int k = 0; k < 3; ++k) EXPECT_EQ(a[k], b[k]) << "vertex " << v.idx();
    }
    EXPECT_EQ(face_list(r), face_list(m));
  } else {
    // STL: float32 positions, vertices merged by position in order of first
    // appearance. Every vertex position is the float rounding of an original
    // one, and every face maps to an original face.
    std::map<std::array<float, 3>, int> original;
    for (auto v : m.vertices()) {
      const auto& a = m.point(v);
      original[{static_cast<float>(a[0]), static_cast<float>(a[1]), static_cast<float>(a[2])}] =
          v.idx();
    }
    ASSERT_EQ(original.size(), m.n_vertices());  // no float collisions in the fixture
    std::vector<int> to_orig(r.n_vertices(), -1);
    for (auto v : r.vertices()) {
      const auto& b = r.point(v);
      const std::array<float, 3> key{static_cast<float>(b[0]), static_cast<float>(b[1]),
                                     static_cast<float>(b[2])};
      EXPECT_EQ(static_cast<double>(key[0]), b[0]);  // exactly a float
      auto it = original.find(key);
      ASSERT_NE(it, original.end());
      const auto& a = m.point(VH(it->second));
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(b[k], a[k], 1e-6 * std::max(1.0, std::abs(a[k])));
      to_orig[static_cast<std::size_t>(v.idx())] = it->second;
    }
    std::set<std::array<int, 3>> orig_faces;
    for (auto f : face_list(m)) orig_faces.insert(f);
    for (auto f : face_list(r)) {
      std::array<int, 3> g{to_orig[static_cast<std::size_t>(f[0])],
                           to_orig[static_cast<std::size_t>(f[1])],
                           to_orig[static_cast<std::size_t>(f[2])]};
      // Same cyclic order up to rotation.
      const bool found = orig_faces.count(g) || orig_faces.count({g[1], g[2], g[0]}) ||
                         orig_faces.count({g[2], g[0], g[1]});
      EXPECT_TRUE(found);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Formats, MeshRoundTrip,
    ::testing::Values(RoundTripCase{".obj", false, true}, RoundTripCase{".off", false, true},
                      RoundTripCase{".ply", false, true}, RoundTripCase{".ply", true, true},
                      RoundTripCase{".stl", false, false}, RoundTripCase{".stl", true, false},
                      RoundTripCase{".OBJ", false, true}, RoundTripCase{".Ply", true, true},
                      RoundTripCase{".STL", true, false}),
    [](const auto& pi) {
      std::string n = pi.param.ext.substr(1) + (pi.param.binary ? "_binary" : "_ascii");
      if (pi.param.ext != ".obj" && pi.param.ext != ".off" && pi.param.ext != ".ply" &&
          pi.param.ext != ".stl") {
        n += "_uppercase";
      }
      return n;
    });

TEST(MeshIo, PrecisionOptionControlsDigits) {
  TempDir dir;
  Mesh m = test::triangle();
  m.point(VH(1))[0] = 1.0 / 3.0;
  WriteOptions wo;
  wo.precision = 0;
  write_mesh(m, dir / "short.obj", wo);
  EXPECT_NE(slurp(dir / "short.obj").find("v 0.3333333333333333 0 0"), std::string::npos);
  wo.precision = 5;
  write_mesh(m, dir / "five.obj", wo);
  EXPECT_NE(slurp(dir / "five.obj").find("v 0.33333 0 0"), std::string::npos);
  EXPECT_EQ(read_mesh(dir / "five.obj").point(VH(1))[0], 0.33333);
  wo.precision = 17;
  write_mesh(m, dir / "p17.off", wo);
  EXPECT_EQ(read_mesh(dir / "p17.off").point(VH(1))[0], 1.0 / 3.0);
  wo.precision = 18;
  EXPECT_THROW(write_mesh(m, dir / "bad.obj", wo), InvalidInput);
  EXPECT_FALSE(fs::exists(dir / "bad.obj"));
}

TEST(MeshIo, ColorsRoundTrip) {
  for (const std::string name : {"c.ply", "cb.ply", "c.off", "c.obj"}) {
    SCOPED_TRACE(name);
    TempDir dir;
    Mesh m = test::icosphere(1);
    m.request_vertex_colors();
    for (auto v : m.vertices()) {
      const int i = v.idx();
      m.set_color(v, Mesh::Color(static_cast<unsigned char>(i * 37 % 256),
                                 static_cast<unsigned char>(255 - i % 256),
                                 static_cast<unsigned char>(i * 101 % 256)));
    }
    WriteOptions wo;
    wo.binary = name == "cb.ply";
    write_mesh(m, dir / name, wo);
    ReadInfo info;
    const Mesh r = read_mesh(dir / name, {}, &info);
    EXPECT_TRUE(info.has_colors);
    ASSERT_TRUE(r.has_vertex_colors());
    ASSERT_EQ(r.n_vertices(), m.n_vertices());
    for (auto v : m.vertices()) EXPECT_EQ(r.color(VH(v.idx())), m.color(v)) << v.idx();

    // Colours can be ignored on read and on write.
    ReadOptions ro;
    ro.read_colors = false;
    EXPECT_FALSE(read_mesh(dir / name, ro).has_vertex_colors());
    wo.colors = false;
    write_mesh(m, dir / name, wo);
    EXPECT_FALSE(read_mesh(dir / name).has_vertex_colors());
  }
}

TEST(MeshIo, ScalarRoundTripPlyExact) {
  for (bool binary : {false, true}) {
    SCOPED_TRACE(binary ? "binary" : "ascii");
    TempDir dir;
    const Mesh m = awkward_mesh();
    std::vector<double> s(m.n_vertices());
    for (std::size_t i = 0; i < s.size(); ++i) {
      s[i] = std::sin(static_cast<double>(i)) * std::pow(10.0, static_cast<double>(i % 40) - 20);
    }
    s[0] = -0.0;
    s[1] = 1e-310;  // subnormal
    s[2] = std::numeric_limits<double>::max();
    WriteOptions wo;
    wo.binary = binary;
    wo.scalar_name = "R";
    wo.scalar = &s;
    write_mesh(m, dir / "s.ply", wo);

    const auto got = read_vertex_scalar(dir / "s.ply", "R");
    ASSERT_TRUE(got.has_value());
    ASSERT_EQ(got->size(), s.size());
    for (std::size_t i = 0; i < s.size(); ++i) EXPECT_EQ((*got)[i], s[i]) << i;
    EXPECT_TRUE(std::signbit((*got)[0]));
    EXPECT_FALSE(read_vertex_scalar(dir / "s.ply", "Q").has_value());

    ReadInfo info;
    const Mesh r = read_mesh(dir / "s.ply", {}, &info);
    EXPECT_EQ(info.vertex_properties, std::vector<std::string>{"R"});
    EXPECT_EQ(r.n_vertices(), m.n_vertices());
    EXPECT_EQ(r.point(VH(5)), m.point(VH(5)));
  }
}

TEST(MeshIo, ScalarWithColorsBinaryPly) {
  TempDir dir;
  Mesh m = test::grid(3, 2);
  m.request_vertex_colors();
  for (auto v : m.vertices()) m.set_color(v, Mesh::Color(1, 2, static_cast<unsigned char>(v.idx())));
  std::vector<double> s(m.n_vertices());
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = 0.1 * static_cast<double>(i);
  WriteOptions wo;
  wo.scalar_name = "geodesic_distance";
  wo.scalar = &s;
  write_mesh(m, dir / "g.ply", wo);
  EXPECT_EQ(*read_vertex_scalar(dir / "g.ply", "geodesic_distance"), s);
  const Mesh r = read_mesh(dir / "g.ply");
  ASSERT_TRUE(r.has_vertex_colors());
  EXPECT_EQ(r.color(VH(7)), Mesh::Color(1, 2, 7));
}

TEST(MeshIo, ScalarErrors) {
  TempDir dir;
  const Mesh m = test::tetrahedron();
  std::vector<double> s(m.n_vertices(), 1.0);
  WriteOptions wo;
  wo.scalar = &s;
  EXPECT_THROW(write_mesh(m, dir / "s.obj", wo), InvalidInput);  // PLY only
  std::vector<double> short_s(m.n_vertices() - 1, 1.0);
  wo.scalar = &short_s;
  EXPECT_THROW(write_mesh(m, dir / "s.ply", wo), InvalidInput);
  s[2] = std::nan("");
  wo.scalar = &s;
  EXPECT_THROW(write_mesh(m, dir / "s.ply", wo), InvalidInput);
  s[2] = 0.0;
  for (const std::string bad : {"", "x", "red", "has space", "new\nline"}) {
    wo.scalar_name = bad;
    EXPECT_THROW(write_mesh(m, dir / "s.ply", wo), InvalidInput) << bad;
  }
  EXPECT_TRUE(dir.entries().empty());
  EXPECT_THROW(read_vertex_scalar(dir / "nothing.obj", "R"), IoError);
  EXPECT_THROW(read_vertex_scalar(dir / "nothing.ply", "R"), IoError);
}

TEST(MeshIo, ReadsForeignPlyScalarsAndFloatColors) {
  TempDir dir;
  spit(dir / "f.ply",
       "ply\r\nformat ascii 1.0\r\ncomment from elsewhere\r\nelement vertex 3\r\n"
       "property float x\r\nproperty float y\r\nproperty float z\r\n"
       "property float red\r\nproperty float green\r\nproperty float blue\r\n"
       "property int quality\r\nproperty list uchar float junk\r\n"
       "element face 1\r\nproperty uchar flags\r\nproperty list uchar uint vertex_indices\r\n"
       "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
       "end_header\r\n"
       "0 0 0 1 0 0.5 7 2 1.5 2.5\r\n1 0 0 0 1 0 -3 0\r\n0 1 0 0 0 1 42 1 9\r\n"
       "5 3 0 1 2\r\n0 1\r\n");
  ReadInfo info;
  const Mesh m = read_mesh(dir / "f.ply", {}, &info);
  EXPECT_EQ(m.n_vertices(), 3u);
  EXPECT_EQ(m.n_faces(), 1u);
  EXPECT_FALSE(info.binary);
  ASSERT_TRUE(m.has_vertex_colors());
  EXPECT_EQ(m.color(VH(0)), Mesh::Color(255, 0, 128));
  EXPECT_EQ(info.vertex_properties, (std::vector<std::string>{"quality", "junk"}));
  EXPECT_EQ(*read_vertex_scalar(dir / "f.ply", "quality"), (std::vector<double>{7, -3, 42}));
  EXPECT_THROW(read_vertex_scalar(dir / "f.ply", "junk"), IoError);  // a list
}

TEST(MeshIo, ReadsBigEndianBinaryPly) {
  TempDir dir;
  std::string body;
  auto be_float = [&](float f) {
    unsigned char b[4];
    std::memcpy(b, &f, 4);
    for (int i = 3; i >= 0; --i) body.push_back(static_cast<char>(b[i]));
  };
  auto be_int = [&](std::int32_t v) {
    for (int i = 3; i >= 0; --i) body.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  };
  const float pts[4][3] = {{0, 0, 0}, {1.5f, 0, 0}, {0, 2.25f, 0}, {0, 0, -1}};
  for (const auto& p : pts) {
    for (float c : p) be_float(c);
  }
  for (const std::array<int, 3> f : {std::array<int, 3>{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}}) {
    body.push_back(3);
    for (int i : f) be_int(i);
  }
  spit(dir / "be.ply",
       "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float "
       "y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n" +
           body);
  ReadInfo info;
  const Mesh m = read_mesh(dir / "be.ply", {}, &info);
  EXPECT_TRUE(info.binary);
  EXPECT_EQ(m.n_vertices(), 4u);
  EXPECT_EQ(m.n_faces(), 4u);
  EXPECT_EQ(m.point(VH(2)), Mesh::Point(0, 2.25, 0));
  EXPECT_EQ(info.skipped_faces, 0u);

  // Truncated binary data is an error, not a short mesh.
  spit(dir / "cut.ply", slurp(dir / "be.ply").substr(0, slurp(dir / "be.ply").size() - 5));
  const std::string msg = error_of([&] { read_mesh(dir / "cut.ply"); });
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  EXPECT_NE(msg.find("cut.ply"), std::string::npos) << msg;
}

TEST(MeshIo, InteroperatesWithOpenMeshIo) {
  TempDir dir;
  const Mesh m = awkward_mesh();
  // Our files are readable by OpenMesh (which reads through float).
  for (const std::string name : {"a.obj", "a.off", "a_ascii.ply", "a.ply"}) {
    WriteOptions wo;
    wo.binary = name == "a.ply";
    write_mesh(m, dir / name, wo);
    Mesh om;
    ASSERT_TRUE(OpenMesh::IO::read_mesh(om, (dir / name).string())) << name;
    EXPECT_EQ(om.n_vertices(), m.n_vertices()) << name;
    EXPECT_EQ(om.n_faces(), m.n_faces()) << name;
    EXPECT_NEAR(om.point(VH(7))[2], m.point(VH(7))[2], 1e-3) << name;
  }
  // OpenMesh's files are readable by us (binary PLY written in float).
  const fs::path p = dir / "om.ply";
  ASSERT_TRUE(OpenMesh::IO::write_mesh(m, p.string(),
                                       OpenMesh::IO::Options(OpenMesh::IO::Options::Binary)));
  const Mesh r = read_mesh(p);
  EXPECT_EQ(r.n_vertices(), m.n_vertices());
  EXPECT_EQ(face_list(r), face_list(m));
  EXPECT_EQ(r.point(VH(3))[0], static_cast<double>(static_cast<float>(m.point(VH(3))[0])));
}

TEST(MeshIo, DeletedElementsAreNotWritten) {
  TempDir dir;
  Mesh m = test::grid(2, 1);  // 6 vertices, 4 faces
  m.request_vertex_status();
  m.request_face_status();
  m.request_edge_status();
  m.request_halfedge_status();
  m.delete_vertex(VH(0), true);  // removes its faces (and the vertex)
  std::size_t live_faces = 0, live_vertices = 0;
  for (auto f : m.faces()) live_faces += f.is_valid() ? 1 : 0;  // skips deleted
  for (auto v : m.vertices()) live_vertices += v.is_valid() ? 1 : 0;
  ASSERT_LT(live_faces, 4u);
  ASSERT_GT(live_faces, 0u);
  ASSERT_LT(live_vertices, 6u);
  ASSERT_EQ(m.n_vertices(), 6u);  // not garbage-collected
  for (const std::string name : {"d.ply", "d.obj", "d.stl"}) {
    write_mesh(m, dir / name);
    const Mesh r = read_mesh(dir / name);
    EXPECT_EQ(r.n_vertices(), live_vertices) << name;
    EXPECT_EQ(r.n_faces(), live_faces) << name;
  }
}

// ---- mesh_io: errors ------------------------------------------------------------

TEST(MeshIoErrors, MissingFileNamesThePath) {
  TempDir dir;
  const fs::path p = dir / "does-not-exist.off";
  const std::string msg = error_of([&] { read_mesh(p); });
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  EXPECT_THROW(read_mesh(p), IoError);
}

TEST(MeshIoErrors, DirectoryIsNotAMesh) {
  TempDir dir;
  fs::create_directory(dir / "x.obj");
  EXPECT_THROW(read_mesh(dir / "x.obj"), IoError);
}

TEST(MeshIoErrors, EmptyFile) {
  TempDir dir;
  for (const std::string name : {"e.off", "e.obj", "e.ply", "e.stl"}) {
    spit(dir / name, "");
    const std::string msg = error_of([&] { read_mesh(dir / name); });
    EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
    EXPECT_NE(msg.find(name), std::string::npos) << msg;
    EXPECT_THROW(read_mesh(dir / name), IoError);
  }
}

TEST(MeshIoErrors, GarbageFiles) {
  TempDir dir;
  const std::string garbage = "hello world, this is not a mesh\n\x01\x02\x03 binary junk\n";
  for (const std::string name : {"g.off", "g.obj", "g.ply", "g.stl"}) {
    spit(dir / name, garbage);
    const std::string msg = error_of([&] { read_mesh(dir / name); });
    EXPECT_NE(msg.find(name), std::string::npos) << msg;
    EXPECT_THROW(read_mesh(dir / name), IoError) << name;
  }
  EXPECT_NE(error_of([&] { read_mesh(dir / "g.off"); }).find("not an OFF file"), std::string::npos);
  EXPECT_NE(error_of([&] { read_mesh(dir / "g.ply"); }).find("not a PLY file"), std::string::npos);
  EXPECT_NE(error_of([&] { read_mesh(dir / "g.obj"); }).find("contains no vertices"),
            std::string::npos);
}

TEST(MeshIoErrors, MalformedContentNamesTheLine) {
  TempDir dir;
  spit(dir / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 zero\nf 1 2 3\n");
  std::string msg = error_of([&] { read_mesh(dir / "bad.obj"); });
  EXPECT_NE(msg.find("bad.obj:3:"), std::string::npos) << msg;
  spit(dir / "bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");
  msg = error_of([&] { read_mesh(dir / "bad.off"); });
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  spit(dir / "nan.off", "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n");
  msg = error_of([&] { read_mesh(dir / "nan.off"); });
  EXPECT_NE(msg.find("non-finite"), std::string::npos) << msg;
  spit(dir / "bin.off", "OFF BINARY\n");
  EXPECT_THROW(read_mesh(dir / "bin.off"), IoError);
}

TEST(MeshIoErrors, NoVerticesOrNoFaces) {
  TempDir dir;
  spit(dir / "nv.obj", "# only a comment\n");
  EXPECT_NE(error_of([&] { read_mesh(dir / "nv.obj"); }).find("contains no vertices"),
            std::string::npos);
  spit(dir / "nf.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n");
  const std::string msg = error_of([&] { read_mesh(dir / "nf.off"); });
  EXPECT_NE(msg.find("contains no faces"), std::string::npos) << msg;
  EXPECT_NE(msg.find("nf.off"), std::string::npos) << msg;
  spit(dir / "allbad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  EXPECT_NE(error_of([&] { read_mesh(dir / "allbad.obj"); }).find("contains no faces"),
            std::string::npos);
}

TEST(MeshIoErrors, UnsupportedExtension) {
  TempDir dir;
  spit(dir / "m.vtk", "whatever");
  for (const fs::path& p : {dir / "m.vtk", dir / "noext"}) {
    const std::string msg = error_of([&] { read_mesh(p); });
    EXPECT_NE(msg.find(".obj, .off, .ply, .stl"), std::string::npos) << msg;
    EXPECT_THROW(read_mesh(p), IoError);
  }
  EXPECT_THROW(write_mesh(test::triangle(), dir / "out.om"), IoError);
  EXPECT_FALSE(fs::exists(dir / "out.om"));
}

TEST(MeshIoErrors, NonFiniteMeshIsNeverWritten) {
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()}) {
    for (const std::string name : {"n.ply", "n.obj", "n.off", "n.stl"}) {
      TempDir dir;
      Mesh m = test::icosphere(1);
      m.point(VH(5))[1] = bad;
      const std::string msg = error_of([&] { write_mesh(m, dir / name); });
      EXPECT_NE(msg.find("vertex 5"), std::string::npos) << msg;
      EXPECT_THROW(write_mesh(m, dir / name), InvalidInput);
      EXPECT_TRUE(dir.entries().empty()) << name;  // no file, no temporary

      // Over an existing file: the old file survives.
      write_mesh(test::tetrahedron(), dir / name);
      const std::string before = slurp(dir / name);
      EXPECT_THROW(write_mesh(m, dir / name), InvalidInput);
      EXPECT_EQ(slurp(dir / name), before);
      EXPECT_EQ(dir.entries(), std::set<std::string>{name});
    }
  }
}

TEST(MeshIoErrors, EmptyMeshIsNotWritten) {
  TempDir dir;
  EXPECT_THROW(write_mesh(Mesh(), dir / "e.ply"), InvalidInput);
  Mesh pts;
  pts.add_vertex(Mesh::Point(0, 0, 0));
  EXPECT_THROW(write_mesh(pts, dir / "p.ply"), InvalidInput);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(MeshIoErrors, WriteIntoMissingDirectory) {
  TempDir dir;
  const fs::path p = dir / "missing" / "m.ply";
  const std::string msg = error_of([&] { write_mesh(test::triangle(), p); });
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
  EXPECT_THROW(write_mesh(test::triangle(), p), IoError);
}

// ---- mesh_io: polygons, skipped faces, OBJ/OFF dialects -------------------------------

TEST(MeshIoFaces, QuadObjIsReportedOrRejected) {
  TempDir dir;
  // Two quads sharing an edge, then a triangle.
  spit(dir / "q.obj",
       "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\nv 3 0 0\n"
       "f 1 2 5 4\nf 2 3 6 5\nf 3 7 6\n");
  ReadInfo info;
  const Mesh m = read_mesh(dir / "q.obj", {}, &info);
  EXPECT_EQ(info.polygons, 2u);
  EXPECT_EQ(info.faces_in_file, 3u);
  EXPECT_EQ(m.n_faces(), 5u);
  EXPECT_EQ(info.faces, 5u);
  EXPECT_EQ(m.n_vertices(), 7u);
  EXPECT_EQ(info.skipped_faces, 0u);
  // Fan triangulation of face 0: (0,1,4) and (0,4,3).
  EXPECT_EQ(face_list(m)[0], (std::array<int, 3>{0, 1, 4}));
  EXPECT_EQ(face_list(m)[1], (std::array<int, 3>{0, 4, 3}));

  ReadOptions strict;
  strict.allow_polygons = false;
  const std::string msg = error_of([&] { read_mesh(dir / "q.obj", strict); });
  EXPECT_NE(msg.find("face 0 (line 8) has 4 vertices"), std::string::npos) << msg;
  EXPECT_NE(msg.find("q.obj"), std::string::npos) << msg;
  EXPECT_THROW(read_mesh(dir / "q.obj", strict), IoError);
}

TEST(MeshIoFaces, AQuadWhoseFanDiagonalIsTakenIsSplitAlongTheOther) {
  TempDir dir;
  // Triangles (0,2,4) and (2,0,5) share the edge 0–2; the quad (0,1,2,3)
  // split along 0–2 would put a third face on it, so it is split along 1–3.
  spit(dir / "d.obj",
       "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 1 1 1\nv 0 0 1\n"
       "f 1 3 5\nf 3 1 6\nf 1 2 3 4\n");
  ReadInfo info;
  const Mesh m = read_mesh(dir / "d.obj", {}, &info);
  EXPECT_EQ(info.skipped_faces, 0u);
  EXPECT_EQ(m.n_faces(), 4u);
  EXPECT_EQ(face_list(m)[2], (std::array<int, 3>{1, 2, 3}));
  EXPECT_EQ(face_list(m)[3], (std::array<int, 3>{1, 3, 0}));
}

TEST(MeshIoFaces, PentagonOffIsTriangulated) {
  TempDir dir;
  spit(dir / "p.off",
       "OFF 6 2 0   # counts on the header line\n"
       "0 0 0\n1 0 0\n1.5 1 0\n0.5 1.5 0\n-0.5 1 0\n# comment line\n2 -1 0\n"
       "5 0 1 2 3 4\n3 0 5 1 255 0 0\n");
  ReadInfo info;
  const Mesh m = read_mesh(dir / "p.off", {}, &info);
  EXPECT_EQ(m.n_faces(), 4u);
  EXPECT_EQ(info.polygons, 1u);
  EXPECT_EQ(m.n_vertices(), 6u);
  ReadOptions strict;
  strict.allow_polygons = false;
  EXPECT_NE(error_of([&] { read_mesh(dir / "p.off", strict); }).find("has 5 vertices"),
            std::string::npos);
}

TEST(MeshIoFaces, NonManifoldAndInvalidFacesAreSkippedAndCounted) {
  TempDir dir;
  // Faces 0..2 share edge 1-2 (third one is a complex edge); face 3 has an
  // out-of-range index; face 4 repeats a vertex; face 5 has 2 vertices.
  spit(dir / "nm.obj",
       "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 -1 0\n"
       "f 1 2 3\nf 2 1 4\nf 1 2 5\nf 1 2 9\nf 1 1 3\nf 1 2\n");
  ReadInfo info;
  const Mesh m = read_mesh(dir / "nm.obj", {}, &info);
  EXPECT_EQ(m.n_vertices(), 5u);  // unlike OpenMesh's reader: no duplicated vertices
  EXPECT_EQ(m.n_faces(), 2u);
  EXPECT_EQ(info.faces_in_file, 6u);
  EXPECT_EQ(info.skipped_faces, 4u);
  EXPECT_NE(info.first_skip_reason.find("face 2 (line 8)"), std::string::npos)
      << info.first_skip_reason;
  EXPECT_NE(info.first_skip_reason.find("complex edge"), std::string::npos)
      << info.first_skip_reason;
  EXPECT_EQ(info.isolated_vertices, 1u);  // vertex 4 (index 5 in the file)

  ReadOptions strict;
  strict.allow_skipped_faces = false;
  const std::string msg = error_of([&] { read_mesh(dir / "nm.obj", strict); });
  EXPECT_NE(msg.find("complex edge"), std::string::npos) << msg;
  EXPECT_THROW(read_mesh(dir / "nm.obj", strict), IoError);

  // OpenMesh's own reader keeps the faces but detaches them.
  Mesh om;
  ASSERT_TRUE(OpenMesh::IO::read_mesh(om, (dir / "nm.obj").string()));
  EXPECT_GT(om.n_vertices(), 5u);
}

TEST(MeshIoFaces, ObjDialect) {
  TempDir dir;
  spit(dir / "d.obj",
       "# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0 1.0\nvt 0 0\nvn 0 0 1\n"
       "v 0 1 0   # trailing comment\ng group\nusemtl m\ns off\n"
       "f 1/1/1 2/1/1 3/1/1\nv 1 1 0\nf -3//1 -1//1 -2//1\n");
  ReadInfo info;
  const Mesh m = read_mesh(dir / "d.obj", {}, &info);
  EXPECT_EQ(m.n_vertices(), 4u);
  ASSERT_EQ(m.n_faces(), 2u);
  EXPECT_EQ(face_list(m)[1], (std::array<int, 3>{1, 3, 2}));
  EXPECT_FALSE(info.has_colors);  // not every vertex had a colour
}

TEST(MeshIoFaces, StlMergesVerticesAndCountsDegenerateFaces) {
  TempDir dir;
  // Tetrahedron as ASCII STL plus one degenerate facet.
  const Mesh t = test::tetrahedron();
  write_mesh(t, dir / "t.stl", WriteOptions{.binary = false});
  std::string text = slurp(dir / "t.stl");
  EXPECT_TRUE(text.starts_with("solid"));
  const auto end = text.rfind("endsolid");
  ASSERT_NE(end, std::string::npos);
  text.insert(end,
              "facet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 0\nvertex 1 1 1\n"
              "endloop\nendfacet\n");
  spit(dir / "deg.stl", text);
  ReadInfo info;
  const Mesh m = read_mesh(dir / "deg.stl", {}, &info);
  EXPECT_EQ(m.n_faces(), 4u);
  EXPECT_EQ(info.faces_in_file, 5u);
  EXPECT_EQ(info.skipped_faces, 1u);
  EXPECT_FALSE(info.first_skip_reason.empty());
  EXPECT_GE(m.n_vertices(), 4u);
  const Mesh ok = read_mesh(dir / "t.stl", {}, &info);
  EXPECT_EQ(ok.n_vertices(), 4u);
  EXPECT_EQ(ok.n_faces(), 4u);
  EXPECT_EQ(info.skipped_faces, 0u);
  EXPECT_FALSE(info.binary);
}

// ---- mesh_io: shared research meshes ----------------------------------------------

TEST(MeshIoData, KnownCounts) {
  const std::vector<std::tuple<std::string, std::size_t, std::size_t>> cases = {
      {"camelhead.off", 11381, 22704}, {"fandisk.obj", 6475, 12946},
      {"bumpy-cube.obj", 19970, 39936}, {"decimated-knight.off", 502, 1000},
      {"bump-domain.obj", 4172, 8058}};
  int found = 0;
  for (const auto& [name, nv, nf] : cases) {
    const auto path = test::data_file(name);
    if (!path) continue;
    ++found;
    ReadInfo info;
    const Mesh m = read_mesh(*path, {}, &info);
    EXPECT_EQ(m.n_vertices(), nv) << name;
    EXPECT_EQ(m.n_faces(), nf) << name;
    EXPECT_EQ(info.faces_in_file, nf) << name;
    EXPECT_EQ(info.skipped_faces, 0u) << name << ": " << info.first_skip_reason;
    EXPECT_EQ(info.polygons, 0u) << name;
  }
  if (found == 0) GTEST_SKIP() << "shared meshes not found (set BLEND_DATA)";
}

TEST(MeshIoData, CamelheadRoundTripsExactlyThroughEveryDoubleFormat) {
  const auto path = test::data_file("camelhead.off");
  if (!path) GTEST_SKIP() << "camelhead.off not found (set BLEND_DATA)";
  const Mesh m = read_mesh(*path);
  // Same positions as OpenMesh's reader up to its float rounding.
  Mesh om;
  ASSERT_TRUE(OpenMesh::IO::read_mesh(om, *path));
  ASSERT_EQ(om.n_vertices(), m.n_vertices());
  double max_err = 0;
  for (auto v : m.vertices()) max_err = std::max(max_err, (om.point(v) - m.point(v)).norm());
  EXPECT_LT(max_err, 1e-6);

  TempDir dir;
  for (const std::string name : {"c.ply", "c.obj", "c.off"}) {
    write_mesh(m, dir / name);
    const Mesh r = read_mesh(dir / name);
    ASSERT_EQ(r.n_vertices(), m.n_vertices());
    EXPECT_TRUE(points(r) == points(m)) << name;
    EXPECT_EQ(face_list(r), face_list(m)) << name;
  }
  // Writing is deterministic: same mesh, same bytes, same hash.
  write_mesh(m, dir / "again.ply");
  EXPECT_EQ(file_sha256(dir / "again.ply"), file_sha256(dir / "c.ply"));
}

// ---- json_io ------------------------------------------------------------------------

TEST(JsonIo, RoundTripAndExactFormatting) {
  TempDir dir;
  const nlohmann::json j = {{"name", "camelhead"}, {"n", 3}, {"v", {1.5, 0.1}}};
  write_json(dir / "a.json", j);
  EXPECT_EQ(slurp(dir / "a.json"),
            "{\n  \"n\": 3,\n  \"name\": \"camelhead\",\n  \"v\": [\n    1.5,\n    0.1\n  ]\n}\n");
  EXPECT_EQ(read_json(dir / "a.json"), j);
  EXPECT_EQ(read_json(dir / "a.json")["v"][1].get<double>(), 0.1);
  EXPECT_EQ(dir.entries(), std::set<std::string>{"a.json"});
}

TEST(JsonIo, ParseErrorNamesFileLineAndColumn) {
  TempDir dir;
  spit(dir / "bad.json", "{\n  \"a\": 1,\n  \"b\": ]\n}\n");
  const std::string msg = error_of([&] { read_json(dir / "bad.json"); });
  EXPECT_NE(msg.find((dir / "bad.json").string() + ":3:8:"), std::string::npos) << msg;
  EXPECT_THROW(read_json(dir / "bad.json"), IoError);
  spit(dir / "empty.json", "");
  EXPECT_THROW(read_json(dir / "empty.json"), IoError);
  const std::string missing = error_of([&] { read_json(dir / "nope.json"); });
  EXPECT_NE(missing.find("nope.json"), std::string::npos) << missing;
  EXPECT_THROW(read_json(dir / "nope.json"), IoError);
}

TEST(JsonIo, NonFiniteNumbersAreRejected) {
  TempDir dir;
  nlohmann::json j = {{"ok", 1}, {"stats", {{"residuals", {0.5, std::nan("")}}}}};
  const std::string msg = error_of([&] { write_json(dir / "r.json", j); });
  EXPECT_NE(msg.find("/stats/residuals/1"), std::string::npos) << msg;
  EXPECT_THROW(write_json(dir / "r.json", j), InvalidInput);
  EXPECT_THROW(write_json(dir / "r.json", std::numeric_limits<double>::infinity()), InvalidInput);
  EXPECT_THROW(write_json(dir / "r.json", nlohmann::json("bad \xff utf8")), InvalidInput);
  EXPECT_TRUE(dir.entries().empty());
}

// ---- sha256 ---------------------------------------------------------------------------

TEST(Sha256, NistVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, IncrementalEqualsOneShotAtAllBlockBoundaries) {
  std::string data;
  for (int i = 0; i < 300; ++i) data.push_back(static_cast<char>(i * 7 + 3));
  for (std::size_t len = 0; len <= data.size(); len += 1) {
    const std::string_view d(data.data(), len);
    Sha256 h;
    for (std::size_t i = 0; i < len;) {
      const std::size_t step = 1 + (i * 13) % 70;
      const std::size_t take = std::min(step, len - i);
      h.update(d.substr(i, take));
      i += take;
    }
    ASSERT_EQ(h.hex_digest(), sha256_hex(d)) << len;
  }
  EXPECT_NE(sha256_hex(std::string_view(data.data(), 64)),
            sha256_hex(std::string_view(data.data(), 65)));
}

TEST(Sha256, FileHash) {
  TempDir dir;
  std::string content(200000, 'x');
  content[12345] = '\0';
  spit(dir / "f.bin", content);
  EXPECT_EQ(file_sha256(dir / "f.bin"), sha256_hex(content));
  spit(dir / "abc.txt", "abc");
  EXPECT_EQ(file_sha256(dir / "abc.txt"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const std::string msg = error_of([&] { file_sha256(dir / "missing"); });
  EXPECT_NE(msg.find("missing"), std::string::npos);
  EXPECT_THROW(file_sha256(dir / "missing"), IoError);
  EXPECT_THROW(file_sha256(dir.path()), IoError);
}
