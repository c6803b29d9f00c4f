// libblend/analysis/sweep.h: placement helpers checked analytically, and the
// placement sweep on the shared real meshes.
#include "libblend/analysis/sweep.h"

#include <gtest/gtest.h>

#include <cmath>

#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/validate.h"
#include "libblend/pipeline/gates.h"
#include "libblend/repair/repair.h"
#include "tests/test_support.h"

using namespace blend;

TEST(Sweep, PlacePatchScalesTurnsAndLifts) {
  const Mesh patch = test::grid(10, 10, 2.0, 1.0);  // faces +z
  const Eigen::Vector3d at(1, 2, 3), n = Eigen::Vector3d(1, 1, 0).normalized();
  const Mesh placed = place_patch(patch, at, n, 0.5, 0.1, 0.3);
  // Scaled by 0.5 / √5 (the grid's diagonal): every distance shrinks by it.
  const double scale = 0.5 / std::sqrt(5.0);
  const auto P = points(patch), Q = points(placed);
  EXPECT_NEAR((Q.row(7) - Q.row(93)).norm(), scale * (P.row(7) - P.row(93)).norm(), 1e-12);
  const Eigen::Vector3d c = points(placed).colwise().mean().transpose();
  EXPECT_LT((c - (at + 0.1 * 0.5 * n)).norm(), 1e-12);
  // Every face now faces along n.
  const MatX3 N = face_normals(placed);
  for (Eigen::Index f = 0; f < N.rows(); ++f) EXPECT_NEAR(N.row(f).dot(n.transpose()), 1.0, 1e-12);
  EXPECT_THROW(place_patch(patch, at, Eigen::Vector3d::Zero(), 0.5, 0.1, 0.0), InvalidInput);
}

TEST(Sweep, SampledPositionsAreReproducibleAndFollowArea) {
  // Boundary vertices carry half (corners a quarter) of an interior one's
  // area; the left half of the grid holds half the area, so about half the
  // samples.
  const Mesh m = test::grid(40, 40);
  const auto a = sample_vertices(m, 400, 5), b = sample_vertices(m, 400, 5);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, sample_vertices(m, 400, 6));
  int left = 0;
  for (int v : a) left += points(m)(v, 0) < 0.5 ? 1 : 0;
  EXPECT_GT(left, 150);
  EXPECT_LT(left, 250);
}

TEST(Sweep, ReliefCentreCutsAHeightFieldDisk) {
  const auto beast = test::data_file("beast.obj");
  if (!beast) GTEST_SKIP() << "shared data not found";
  const Mesh source = io::read_mesh(*beast);
  const double radius = 0.08 * bounding_box_diagonal(source);
  const Mesh disk = cut_disk(source, relief_center(source, radius, 32, 1), radius);
  EXPECT_EQ(validate(disk).boundary_loops, 1);
  EXPECT_EQ(validate(disk).euler_characteristic, 1);
  EXPECT_LT(facing_away_share(disk), 0.01);
}

// The sweep on real meshes: relief disks cut out of the scanned-style beast
// and of the ogre sculpt (repaired first, as it comes with defects), at 20%
// of each base's diagonal, over closed organic bases and a coarse
// 502-vertex one. Every transfer succeeds or fails with CannotFit.
TEST(Sweep, RealMeshesAtTwentyPercentOfTheDiagonal) {
  const auto beast = test::data_file("beast.obj"), ogre = test::data_file("ogre.obj");
  const auto cheb = test::data_file("cheburashka.obj"), homer = test::data_file("homer.obj"),
             knight = test::data_file("decimated-knight.off");
  if (!beast || !ogre || !cheb || !homer || !knight) GTEST_SKIP() << "shared data not found";
  auto relief_disk = [](const Mesh& source) {
    const double radius = 0.08 * bounding_box_diagonal(source);
    return cut_disk(source, relief_center(source, radius, 32, 1), radius);
  };
  const std::vector<NamedMesh> patches = {
      {"beast", relief_disk(io::read_mesh(*beast))},
      {"ogre", relief_disk(repair(io::read_mesh(*ogre)).mesh)}};
  const std::vector<NamedMesh> bases = {{"cheburashka", io::read_mesh(*cheb)},
                                        {"homer", io::read_mesh(*homer)},
                                        {"decimated-knight", io::read_mesh(*knight)}};
  SweepOptions o;
  o.positions = 8;
  o.patch_size = 0.2;
  const SweepResult r = run_sweep(bases, patches, o);
  ASSERT_EQ(r.cases.size(), 48u);
  for (const auto& c : r.cases)
    if (!c.ok) {
      EXPECT_EQ(c.error_type, "CannotFit") << c.base << " " << c.position << ": " << c.message;
    }
  EXPECT_GE(r.success_rate(), 0.95);
  RecordProperty("success_rate", std::to_string(r.success_rate()));
}

// A patch that is no height field — most of a closed organic mesh, open at
// one spot, like a whole head open at the neck — is named as such: by the
// height_field gate when the transfer runs through, or in the error of the
// stage that fails.
TEST(Sweep, APatchThatWrapsAroundIsNamedAsNoHeightField) {
  const auto cheb = test::data_file("cheburashka.obj"), homer = test::data_file("homer.obj");
  if (!cheb || !homer) GTEST_SKIP() << "shared data not found";
  const Mesh source = io::read_mesh(*cheb);
  const Mesh head = cut_disk(source, 0, 0.5 * bounding_box_diagonal(source));
  EXPECT_GT(facing_away_share(head), 0.2);
  const Mesh base = io::read_mesh(*homer);
  const int v = sample_vertices(base, 1, 3)[0];
  const Mesh placed = place_patch(head, points(base).row(v).transpose(),
                                  vertex_normals(base).row(v).transpose(),
                                  0.2 * bounding_box_diagonal(base), 0.02, 0.0);
  try {
    const TransferResult r = transfer(placed, base);
    bool failed = false;
    for (const auto& g : r.gates)
      if (g.name == "height_field") failed = !g.passed;
    EXPECT_TRUE(failed);
    bool warned = false;
    for (const auto& w : r.warnings) warned = warned || w.find("no height field") != std::string::npos;
    EXPECT_TRUE(warned);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no height field"), std::string::npos) << e.what();
  }
}
