// blend quality: the report on files, as a table and as JSON, and its exit
// codes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "io/mesh_io.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using namespace blend;

namespace {

class CliQuality : public blend::test::TempDirTest {};

}  // namespace

TEST_F(CliQuality, JsonReportOfATetrahedron) {
  io::write_mesh(test::tetrahedron(), path("tet.off"));
  const auto r = test::run_blend("quality --json " + path("tet.off"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["vertices"], 4);
  EXPECT_EQ(j["faces"], 4);
  EXPECT_NEAR(j["min_angle_deg"].get<double>(), 60.0, 1e-6);
  EXPECT_NEAR(j["aspect_ratio"]["max"].get<double>(), 1.0, 1e-6);
  EXPECT_EQ(j["boundary_loops"], 0);
  EXPECT_EQ(j["genus"], 0);
  EXPECT_EQ(j["self_intersections"], 0);
  EXPECT_EQ(j["closed"], true);
  EXPECT_EQ(j["manifold"], true);
}

TEST_F(CliQuality, AgainstAShiftedPatchReportsTheShift) {
  // A 2×2 plane and a 1×1 patch grid 0.01 above its middle: the part of the
  // plane over the patch is 0.01 away everywhere, the rest is left out.
  Mesh plane = test::grid(20, 20, 2.0, 2.0);
  Mesh patch = test::grid(10, 10, 1.0, 1.0);
  points(patch).col(0).array() += 0.5;
  points(patch).col(1).array() += 0.5;
  points(patch).col(2).array() += 0.01;
  io::write_mesh(plane, path("plane.ply"));
  io::write_mesh(patch, path("patch.ply"));
  const auto r = test::run_blend("quality --json --against " + path("patch.ply") + " " + path("plane.ply"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_NEAR(j["against"]["hausdorff"].get<double>(), 0.01, 1e-12);
  EXPECT_NEAR(j["against"]["rms"].get<double>(), 0.01, 1e-12);
  // Patch vertices (121) and the plane's vertices strictly inside the patch's
  // footprint (9 × 9).
  EXPECT_EQ(j["against"]["samples"], 121 + 81);
  EXPECT_EQ(j["boundary_loops"], 1);
}

TEST_F(CliQuality, TableNamesEveryMeasure) {
  io::write_mesh(test::icosphere(2), path("s.obj"));
  const auto r = test::run_blend("quality " + path("s.obj"));
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* key : {"min angle", "mean angle", "aspect ratio", "degenerate faces",
                          "flipped faces", "non-manifold", "boundary loops", "genus",
                          "self-intersections"})
    EXPECT_NE(r.output.find(key), std::string::npos) << key << "\n" << r.output;
}

TEST_F(CliQuality, ExitCodes) {
  EXPECT_EQ(test::run_blend("quality " + path("missing.off")).code, 5);
  EXPECT_EQ(test::run_blend("quality").code, 2);
  io::write_mesh(test::tetrahedron(), path("tet.off"));
  const auto r = test::run_blend("quality " + path("tet.off") + " --against " + path("nope.ply"));
  EXPECT_EQ(r.code, 5) << r.output;
  EXPECT_NE(r.output.find("nope.ply"), std::string::npos) << r.output;
}
