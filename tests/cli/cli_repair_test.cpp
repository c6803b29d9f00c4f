// blend repair: the repaired file passes `blend info --strict`, the report,
// the flags and the exit codes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "io/mesh_io.h"
#include "libblend/core/validate.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using namespace blend;

namespace {

class CliRepair : public blend::test::TempDirTest {};

nlohmann::json read_json(const std::string& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

// A 2×2 grid with an isolated vertex and a bow-tie fan at corner 0.
void write_messy_obj(const std::string& file) {
  std::ofstream f(file);
  f << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 9 9 9\n"
       "v -1 0 0\nv -1 -1 0\n"
       "f 1 2 3\nf 1 3 4\nf 1 6 7\n";
}

}  // namespace

TEST_F(CliRepair, OgreRepairedPassesInfoStrict) {
  const auto ogre = test::data_file("ogre.obj");
  if (!ogre) GTEST_SKIP() << "ogre.obj not found (../shared/data or $BLEND_DATA)";
  ASSERT_EQ(test::run_blend("info --strict " + *ogre).code, 3);
  const auto r = test::run_blend("repair " + *ogre + " --out " + path("ogre.obj") + " --report " +
                                 path("ogre.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("merged 9 duplicate points"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("degenerate face"), std::string::npos) << r.output;
  const auto info = test::run_blend("info --strict " + path("ogre.obj"));
  EXPECT_EQ(info.code, 0) << info.output;
  const auto j = read_json(path("ogre.json"));
  EXPECT_EQ(j["program"], "blend");
  EXPECT_EQ(j["command"], "repair");
  EXPECT_EQ(j["inputs"][0]["path"], *ogre);
  EXPECT_TRUE(j["inputs"][0].contains("sha256"));
  EXPECT_TRUE(j["outputs"][0].contains("sha256"));
  EXPECT_EQ(j["options"]["keep"], "significant");
  EXPECT_EQ(j["repair"]["valid"], true);
  EXPECT_EQ(j["repair"]["duplicate_points_merged"], 9);
  EXPECT_GE(j["repair"]["degenerate_faces_removed"].get<int>(), 4);
  EXPECT_EQ(j["repair"]["faces_after"].get<std::size_t>(),
            io::read_mesh(path("ogre.obj")).n_faces());
  // --no-merge: the three non-manifold vertices are split instead.
  const auto split = test::run_blend("repair " + *ogre + " --no-merge --out " + path("split.ply"));
  ASSERT_EQ(split.code, 0) << split.output;
  EXPECT_NE(split.output.find("split 3 non-manifold vertices"), std::string::npos) << split.output;
  EXPECT_EQ(test::run_blend("info --strict " + path("split.ply")).code, 0);
}

TEST_F(CliRepair, BeastRepairedPassesInfoStrict) {
  const auto beast = test::data_file("beast.obj");
  if (!beast) GTEST_SKIP() << "beast.obj not found (../shared/data or $BLEND_DATA)";
  const auto r = test::run_blend("repair " + *beast + " --out " + path("beast.obj") +
                                 " --report " + path("beast.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(test::run_blend("info --strict " + path("beast.obj")).code, 0);
  const auto j = read_json(path("beast.json"));
  EXPECT_EQ(j["repair"]["valid"], true);
  EXPECT_EQ(j["repair"]["faces_after"], 64618);
}

TEST_F(CliRepair, SmallMeshCountsAndKeepFlags) {
  write_messy_obj(path("messy.obj"));
  ASSERT_EQ(test::run_blend("info --strict " + path("messy.obj")).code, 3);
  auto r = test::run_blend("repair " + path("messy.obj") + " --keep all --out " + path("a.off") +
                           " --report " + path("a.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(test::run_blend("info --strict " + path("a.off")).code, 0);
  auto j = read_json(path("a.json"))["repair"];
  EXPECT_EQ(j["isolated_vertices_removed"], 1);
  EXPECT_EQ(j["non_manifold_vertices_split"], 1);
  EXPECT_EQ(j["components_after"], 2);
  EXPECT_EQ(j["faces_after"], 3);
  // --keep largest (the square, 2 faces) and --keep 2 (both).
  r = test::run_blend("-q repair " + path("messy.obj") + " --keep largest --out " + path("b.off") +
                      " --report " + path("b.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(read_json(path("b.json"))["repair"]["faces_after"], 2);
  EXPECT_EQ(io::read_mesh(path("b.off")).n_faces(), 2u);
  r = test::run_blend("-q repair " + path("messy.obj") + " --keep 2 --out " + path("c.off") +
                      " --report " + path("c.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(read_json(path("c.json"))["repair"]["faces_after"], 3);
  EXPECT_EQ(read_json(path("c.json"))["options"]["keep_count"], 2);
}

TEST_F(CliRepair, KeepIsolatedWithStrictWritesAndExits3) {
  write_messy_obj(path("messy.obj"));
  const auto r = test::run_blend("repair " + path("messy.obj") +
                                 " --keep-isolated --strict --out " + path("k.obj"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("isolated"), std::string::npos) << r.output;
  EXPECT_EQ(validate(io::read_mesh(path("k.obj"))).isolated_vertices, 1);
}

TEST_F(CliRepair, NoSplitRefusesABowTie) {
  write_messy_obj(path("messy.obj"));
  const auto r =
      test::run_blend("repair " + path("messy.obj") + " --no-split --out " + path("x.obj"));
  EXPECT_EQ(r.code, 4) << r.output;
  EXPECT_FALSE(fs::exists(path("x.obj")));
}

TEST_F(CliRepair, ExitCodes) {
  // A missing file: 5, nothing written.
  auto r = test::run_blend("repair " + path("nope.obj") + " --out " + path("x.obj"));
  EXPECT_EQ(r.code, 5) << r.output;
  EXPECT_NE(r.output.find("nope.obj"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("x.obj")));
  write_messy_obj(path("messy.obj"));
  // No --out: 2.
  EXPECT_EQ(test::run_blend("repair " + path("messy.obj")).code, 2);
  // Bad option values: 3, naming the flag, before reading the file.
  r = test::run_blend("repair " + path("nope.obj") + " --needle-threshold 0.5 --out " +
                      path("x.obj"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("--needle-threshold"), std::string::npos) << r.output;
  r = test::run_blend("repair " + path("messy.obj") + " --keep biggest --out " + path("x.obj"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("--keep"), std::string::npos) << r.output;
  EXPECT_EQ(
      test::run_blend("repair " + path("messy.obj") + " --keep 0 --out " + path("x.obj")).code, 3);
  EXPECT_FALSE(fs::exists(path("x.obj")));
}
