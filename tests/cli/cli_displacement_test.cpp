// blend export-map / apply-map end to end: the round trip through an EXR
// file and the exit codes of bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "io/exr.h"
#include "io/mesh_io.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using namespace blend;

namespace {

class CliDisplacement : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(fs::path(BLEND_BINARY_DIR) / "experiments" / "blend"))
      GTEST_SKIP() << "the blend program is not built (cmake --build ... --target blend)";
    dir_ = fs::temp_directory_path() /
           ("blend-clidisp-" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

synth::Patch bump() {
  synth::BumpOptions o;
  o.patch.resolution = 65;
  o.count = 1;
  o.amplitude = 0.05;
  o.sigma = 0.1;
  o.patch.seed = 3;
  return synth::bump_patch(o);
}

}  // namespace

TEST_F(CliDisplacement, ExportWithThinPlateThenApplyOnAPlaneReproducesTheBump) {
  const synth::Patch p = bump();
  io::write_mesh(p.mesh, path("patch.ply"));
  io::write_mesh(make_mesh(p.support, faces(p.mesh)), path("thin.ply"));
  const Mesh base = synth::plane({.size_x = 2, .size_y = 2, .nx = 81, .ny = 81});
  io::write_mesh(base, path("base.ply"));
  auto r = test::run_blend("-q export-map --patch " + path("patch.ply") + " --thinplate " +
                           path("thin.ply") + " --mask all --anchor " +
                           std::to_string(32 * 65 + 32) + " --resolution 64 --out " +
                           path("m.exr") + " --report " + path("export.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const DisplacementMap map = io::read_displacement_exr(path("m.exr"));
  EXPECT_EQ(map.width, 64 + 4);
  EXPECT_NE(map.source.find("patch.ply"), std::string::npos) << map.source;
  EXPECT_EQ(map.software.rfind("blend ", 0), 0u) << map.software;
  {
    std::ifstream in(path("export.json"));
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j["map"]["width"], 68);
    EXPECT_EQ(j["export"]["anchor"], 32 * 65 + 32);
  }
  r = test::run_blend("-q apply-map --base " + path("base.ply") + " --map " + path("m.exr") +
                      " --at " + std::to_string(40 * 81 + 40) + " --out " + path("out.ply") +
                      " --report " + path("apply.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const Mesh out = io::read_mesh(path("out.ply"));
  ASSERT_EQ(out.n_vertices(), base.n_vertices());
  // Error bound (tests/maps/displacement_test.cpp): ¼ M (h_p² + τ²), M = A/σ².
  const double tau = 1.0 / 64, hp = 1.0 / 64, bound = 0.25 * 5.0 * (hp * hp + tau * tau) + 1e-7;
  const ConstPointsMap B = points(base), D = points(out);
  int compared = 0;
  for (Eigen::Index i = 0; i < B.rows(); ++i) {
    const Eigen::Vector2d q = B.row(i).head<2>().transpose();
    if (q.cwiseAbs().maxCoeff() > 0.5 - tau) continue;
    double h = synth::feature_height(p.features[0], q);
    EXPECT_NEAR(D(i, 2), h, bound) << "vertex " << i;
    ++compared;
  }
  EXPECT_GT(compared, 1000);
  std::ifstream in(path("apply.json"));
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["apply"]["uncovered_texels"], 0);
  EXPECT_GT(j["apply"]["displaced_vertices"].get<int>(), compared);
}

TEST_F(CliDisplacement, ExportWithoutThinPlateSegmentsThePatch) {
  const synth::Patch p = bump();
  io::write_mesh(p.mesh, path("patch.ply"));
  const auto r = test::run_blend("-q export-map --patch " + path("patch.ply") + " --out " +
                                 path("m.exr") + " --resolution 48");
  ASSERT_EQ(r.code, 0) << r.output;
  const DisplacementMap map = io::read_displacement_exr(path("m.exr"));
  // The biharmonic fill removes the bump: the peak detail height is close
  // to the amplitude (the fill under the bump is not exactly the plane).
  float peak = 0.0f, masked = 0.0f;
  for (std::size_t t = 0; t < map.texels(); ++t) {
    peak = std::max(peak, map.dz[t]);
    masked += map.mask[t] > 0.0f;
  }
  EXPECT_NEAR(peak, 0.05, 0.01);
  EXPECT_GT(masked, 0.0f);
  EXPECT_LT(masked, 0.5f * float(48 * 48));  // the feature mask, not the footprint
  EXPECT_NE(map.source.find("computed"), std::string::npos) << map.source;
}

TEST_F(CliDisplacement, BadInputGetsTheDocumentedExitCodes) {
  const synth::Patch p = bump();
  io::write_mesh(p.mesh, path("patch.ply"));
  io::write_mesh(synth::plane({}), path("base.ply"));
  std::ofstream(path("fake.exr")) << "not an image\n";
  // Missing files: IO (5), naming the file.
  auto r = test::run_blend("export-map --patch " + path("nope.ply") + " --out " + path("m.exr"));
  EXPECT_EQ(r.code, 5) << r.output;
  EXPECT_NE(r.output.find("nope.ply"), std::string::npos) << r.output;
  r = test::run_blend("apply-map --base " + path("base.ply") + " --map " + path("nope.exr") +
                      " --at 0 --out " + path("o.ply"));
  EXPECT_EQ(r.code, 5) << r.output;
  EXPECT_NE(r.output.find("nope.exr"), std::string::npos) << r.output;
  r = test::run_blend("apply-map --base " + path("base.ply") + " --map " + path("fake.exr") +
                      " --at 0 --out " + path("o.ply"));
  EXPECT_EQ(r.code, 5) << r.output;
  EXPECT_NE(r.output.find("not an OpenEXR file"), std::string::npos) << r.output;
  // Invalid values: 3.
  r = test::run_blend("export-map --patch " + path("patch.ply") + " --out " + path("m.exr") +
                      " --resolution 1");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_FALSE(fs::exists(path("m.exr")));
  ASSERT_EQ(test::run_blend("-q export-map --patch " + path("patch.ply") + " --out " +
                            path("m.exr") + " --resolution 16")
                .code,
            0);
  r = test::run_blend("apply-map --base " + path("base.ply") + " --map " + path("m.exr") +
                      " --at 999999 --out " + path("o.ply"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("out of range"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("o.ply")));
  // A thin-plate with another connectivity: 3.
  io::write_mesh(synth::plane({}), path("thin.ply"));
  r = test::run_blend("export-map --patch " + path("patch.ply") + " --thinplate " +
                      path("thin.ply") + " --out " + path("m2.exr"));
  EXPECT_EQ(r.code, 3) << r.output;
  // Usage errors: 2.
  r = test::run_blend("apply-map --base " + path("base.ply") + " --map " + path("m.exr") +
                      " --out " + path("o.ply"));
  EXPECT_EQ(r.code, 2) << r.output;
  r = test::run_blend("apply-map --base " + path("base.ply") + " --map " + path("m.exr") +
                      " --at 0 --mode sideways --out " + path("o.ply"));
  EXPECT_EQ(r.code, 2) << r.output;
  // Refinement: a negative edge, or both flags, is invalid (3); an edge
  // that would add too many vertices too, before any work, naming the cap.
  for (const std::string bad : {" --refine-edge -1", " --refine --refine-edge 0.1",
                                " --refine-edge 1e-9"}) {
    r = test::run_blend("apply-map --base " + path("base.ply") + " --map " + path("m.exr") +
                        " --at 0" + bad + " --out " + path("o.ply"));
    EXPECT_EQ(r.code, 3) << bad << ": " << r.output;
    EXPECT_FALSE(fs::exists(path("o.ply"))) << bad;
  }
  EXPECT_NE(r.output.find("max_added_vertices"), std::string::npos) << r.output;
}

// apply-map --refine on a base coarser than the map: the report gives the
// added vertices and the deviation from the map's own surface, which
// refinement brings down; the result has the base's vertices first.
TEST_F(CliDisplacement, RefineAddsVerticesUnderTheMapAndReportsTheDeviation) {
  const synth::Patch p = bump();
  io::write_mesh(p.mesh, path("patch.ply"));
  const Mesh base = synth::plane({.size_x = 2, .size_y = 2, .nx = 11, .ny = 11});  // edges 0.2
  io::write_mesh(base, path("base.ply"));
  ASSERT_EQ(test::run_blend("-q export-map --patch " + path("patch.ply") + " --out " + path("m.exr")).code, 0);
  double deviation[2];
  for (int k = 0; k < 2; ++k) {
    const auto r = test::run_blend("-q apply-map --base " + path("base.ply") + " --map " + path("m.exr") +
                                   " --at 60" + (k ? " --refine" : "") + " --out " + path("o.ply") +
                                   " --report " + path("a.json"));
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream in(path("a.json"));
    const auto j = nlohmann::json::parse(in);
    deviation[k] = j["apply"]["deviation"]["max_relative"].get<double>();
    const Mesh out = io::read_mesh(path("o.ply"));
    EXPECT_EQ(out.n_vertices(), base.n_vertices() + j["apply"]["vertices_added"].get<size_t>());
    EXPECT_EQ(j["apply"]["vertices_added"].get<int>() > 0, k == 1);
    EXPECT_NEAR(j["apply"]["deviation"]["map_height"].get<double>(), 0.05, 0.005);
  }
  std::printf("bump map on a 0.2-edge plane: deviation / height %.3f without, %.4f with --refine\n",
              deviation[0], deviation[1]);
  EXPECT_GT(deviation[0], 0.2);
  EXPECT_LT(deviation[1], 0.01);
}

// Long-tailed bumps (height = width parameter) exported with the default
// split and applied onto a plane whose vertices continue the patch's grid:
// the tallest bump comes back within 2% of the patch's own peak. With the
// height split the tails stay in the thin-plate, so the map lacks them.
TEST_F(CliDisplacement, ExportThenApplyKeepsTheHeightOfLongTailedBumps) {
  for (int res : {49, 65}) {
    synth::BumpOptions o;
    o.patch.resolution = res;
    o.count = 4;
    o.amplitude = 0.05;
    o.sigma = 0.05;
    const synth::Patch p = test::interior_bump_patch(o, 4.0);
    io::write_mesh(p.mesh, path("patch.ply"));
    const double peak = *std::max_element(p.height.begin(), p.height.end());
    const int n = 2 * (res - 1) + 1;  // twice the patch's side, the same spacing
    const Mesh base = synth::plane({.size_x = 2, .size_y = 2, .nx = n, .ny = n});
    io::write_mesh(base, path("base.ply"));
    double err[2] = {0, 0};
    int k = 0;
    for (const std::string split : {"height", "whole"}) {
      const std::string extra = split == "whole" ? "" : " --split " + split;
      auto r = test::run_blend("-q export-map --patch " + path("patch.ply") + extra +
                               " --anchor " + std::to_string((res / 2) * res + res / 2) +
                               " --out " + path("m.exr") + " --report " + path("export.json"));
      ASSERT_EQ(r.code, 0) << r.output;
      r = test::run_blend("-q apply-map --base " + path("base.ply") + " --map " + path("m.exr") +
                          " --at " + std::to_string((n / 2) * n + n / 2) + " --out " + path("out.ply"));
      ASSERT_EQ(r.code, 0) << r.output;
      err[k++] = std::abs(points(io::read_mesh(path("out.ply"))).col(2).maxCoeff() - peak) / peak;
      std::ifstream in(path("export.json"));
      EXPECT_EQ(nlohmann::json::parse(in)["options"]["split"], split);
    }
    std::printf("export-map / apply-map, long-tailed bumps %d²: tallest bump's height error: "
                "height split %.2f%%, default split %.2f%%\n", res, 100 * err[0], 100 * err[1]);
    EXPECT_LT(err[1], 0.02);
    EXPECT_GT(err[0], 2 * err[1]);
  }
}
