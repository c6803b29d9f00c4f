// blend transfer --merge none|stitch|morph [--refine EDGE] from the command
// line, on the demo's inputs (a closed blade base and a bump patch placed off
// its leading edge, written by `blend demo`).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "io/mesh_io.h"
#include "libblend/core/validate.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using blend::test::run_blend;

namespace {

class CliMerge : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs each test in its own process, in parallel.
    dir_ = fs::temp_directory_path() / ("blend-cli-merge-" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const auto r = run_blend("-q demo --patch-resolution 25 --out " + (dir_ / "demo").string());
    ASSERT_EQ(r.code, 0) << r.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static std::string transfer(const std::string& extra) {
    return "-q transfer --patch " + path("demo/patch.ply") + " --base " + path("demo/base.ply") +
           " " + extra;
  }
  static fs::path dir_;
};
fs::path CliMerge::dir_;

nlohmann::json read_json(const std::string& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

}  // namespace

// Default (none): --out is P′ alone, as before.
TEST_F(CliMerge, NoneWritesTheBlendedPatch) {
  const auto r = run_blend(transfer("--out " + path("p.ply")));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto patch = blend::io::read_mesh(path("demo/patch.ply"));
  const auto out = blend::io::read_mesh(path("p.ply"));
  EXPECT_EQ(out.n_vertices(), patch.n_vertices());
  EXPECT_EQ(out.n_faces(), patch.n_faces());
}

// Morph without refinement keeps the base's vertex and face counts; with
// --refine the base gains vertices under the footprint and stays one closed
// genus-0 mesh; the report carries the merge's quality and deviation.
TEST_F(CliMerge, MorphWritesTheMorphedBase) {
  const auto base = blend::io::read_mesh(path("demo/base.ply"));
  const auto r0 = run_blend(transfer("--merge morph --out " + path("m0.ply") + " --report " +
                                     path("m0.json")));
  ASSERT_EQ(r0.code, 0) << r0.output;
  const auto m0 = blend::io::read_mesh(path("m0.ply"));
  EXPECT_EQ(m0.n_vertices(), base.n_vertices());
  EXPECT_EQ(m0.n_faces(), base.n_faces());
  const auto j0 = read_json(path("m0.json"));
  EXPECT_EQ(j0["merge_options"]["method"], "morph");
  EXPECT_EQ(j0["merge"]["vertices_added"], 0);
  EXPECT_GT(j0["merge"]["moved_vertices"].get<int>(), 0);

  const auto r1 = run_blend(transfer("--merge morph --refine patch --out " + path("m1.ply") +
                                     " --blended-out " + path("m1-patch.ply") + " --report " +
                                     path("m1.json")));
  ASSERT_EQ(r1.code, 0) << r1.output;
  const auto m1 = blend::io::read_mesh(path("m1.ply"));
  const auto j1 = read_json(path("m1.json"));
  const int added = j1["merge"]["vertices_added"].get<int>();
  EXPECT_GT(added, 0);
  EXPECT_EQ(m1.n_vertices(), base.n_vertices() + static_cast<size_t>(added));
  const auto v = blend::validate(m1);
  EXPECT_TRUE(v.ok()) << v.summary();
  EXPECT_EQ(v.boundary_loops, 0);
  EXPECT_EQ(v.components, 1);
  EXPECT_EQ(v.genus, 0);
  EXPECT_TRUE(j1["merge"]["quality"]["closed"].get<bool>());
  EXPECT_LE(j1["merge"]["max_footprint_edge"].get<double>(),
            j1["merge"]["refine_edge"].get<double>() * (1 + 1e-12));
  // Refinement reproduces P′ better than the coarse base does.
  EXPECT_LT(j1["merge"]["deviation"]["hausdorff"].get<double>(),
            j0["merge"]["deviation"]["hausdorff"].get<double>());
  // P′ alone, on request.
  EXPECT_EQ(blend::io::read_mesh(path("m1-patch.ply")).n_vertices(),
            blend::io::read_mesh(path("demo/patch.ply")).n_vertices());
  EXPECT_EQ(j1["outputs"].size(), 2u);
}

// Stitch: one closed mesh made of the kept base vertices and the patch's.
// The fit's region hugs the patch, so no extra band is removed around it.
TEST_F(CliMerge, StitchWritesOneClosedMesh) {
  const auto r = run_blend(transfer("--merge stitch --stitch-band 0 --out " + path("s.ply") +
                                    " --report " + path("s.json")));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto s = blend::io::read_mesh(path("s.ply"));
  const auto v = blend::validate(s);
  EXPECT_TRUE(v.manifold()) << v.summary();
  EXPECT_EQ(v.boundary_loops, 0);
  EXPECT_EQ(v.components, 1);
  const auto patch = blend::io::read_mesh(path("demo/patch.ply"));
  const auto j = read_json(path("s.json"));
  EXPECT_EQ(j["merge"]["method"], "stitch");
  EXPECT_GT(j["merge"]["base_faces_removed"].get<int>(), 0);
  // Kept base vertices + every patch vertex.
  const auto base = blend::io::read_mesh(path("demo/base.ply"));
  EXPECT_GT(s.n_vertices(), patch.n_vertices());
  EXPECT_LT(s.n_vertices(), base.n_vertices() + patch.n_vertices());
  EXPECT_TRUE(j["merge"]["quality"]["closed"].get<bool>());
}

// Bad values: a usage error (2) or invalid input (3) with a message, and no
// output file.
TEST_F(CliMerge, BadMergeValuesFailWithAMessage) {
  const auto foo = run_blend(transfer("--merge foo --out " + path("bad1.ply")));
  EXPECT_EQ(foo.code, 2) << foo.output;
  EXPECT_NE(foo.output.find("--merge"), std::string::npos) << foo.output;
  const auto neg = run_blend(transfer("--merge morph --refine -1 --out " + path("bad2.ply")));
  EXPECT_EQ(neg.code, 3) << neg.output;
  EXPECT_NE(neg.output.find("--refine must be a positive"), std::string::npos) << neg.output;
  const auto word = run_blend(transfer("--merge morph --refine big --out " + path("bad3.ply")));
  EXPECT_EQ(word.code, 3) << word.output;
  const auto wrong = run_blend(transfer("--merge stitch --refine 0.01 --out " + path("bad4.ply")));
  EXPECT_EQ(wrong.code, 3) << wrong.output;
  EXPECT_NE(wrong.output.find("--merge morph only"), std::string::npos) << wrong.output;
  // Absurdly small: refused by the vertex cap.
  const auto tiny = run_blend(transfer("--merge morph --refine 1e-6 --out " + path("bad5.ply")));
  EXPECT_EQ(tiny.code, 3) << tiny.output;
  EXPECT_NE(tiny.output.find("max_added_vertices"), std::string::npos) << tiny.output;
  for (const char* f : {"bad1.ply", "bad2.ply", "bad3.ply", "bad4.ply", "bad5.ply"})
    EXPECT_FALSE(fs::exists(path(f))) << f;
}
