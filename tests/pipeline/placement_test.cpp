// libblend/pipeline/placement.h and io/references.h
#include "libblend/pipeline/placement.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <fstream>

#include "io/references.h"
#include "libblend/core/errors.h"
#include "tests/test_support.h"

using namespace blend;

namespace {
Mesh shifted_grid(int n, double dz) {
  Mesh m = test::grid(n, n);
  points(m).col(2).array() += dz;
  return m;
}
}  // namespace

TEST(Placement, AutoReferencesAreTheClosestPairsWithDistinctPatchVertices) {
  // Base: flat grid; patch: a smaller grid tilted so its x = 0 edge is closest.
  const Mesh base = test::grid(20, 20, 2.0, 2.0);
  Mesh patch = test::grid(10, 10, 1.0, 1.0);
  auto P = points(patch);
  P.col(0).array() += 0.5;
  P.col(1).array() += 0.5;
  P.col(2) = (0.01 + 0.2 * (P.col(0).array() - 0.5)).matrix();
  const auto refs = auto_references(patch, base, {.k = 11});
  ASSERT_EQ(refs.size(), 11u);
  std::set<int> used;
  for (const auto& r : refs) {
    EXPECT_TRUE(used.insert(r.patch_vertex).second);
    // The 11 closest patch vertices are the x = 0.5 column (height 0.01).
    EXPECT_NEAR(P(r.patch_vertex, 0), 0.5, 1e-12);
    // Each base vertex is the nearest one to its patch vertex.
    const Eigen::Vector3d bp = reference_point(base, r);
    EXPECT_NEAR((bp - P.row(r.patch_vertex).transpose()).norm(), 0.01, 1e-12);
  }
  EXPECT_NO_THROW(check_references(refs, patch, base));
}

TEST(Placement, FarAwayPatchIsRefused) {
  const Mesh base = test::grid(5, 5);
  const Mesh patch = shifted_grid(5, 10.0);
  try {
    auto_references(patch, base);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("away from the base"), std::string::npos);
  }
  EXPECT_NO_THROW(auto_references(patch, base, {.max_distance = 20.0}));
  EXPECT_THROW(auto_references(patch, base, {.k = 1}), InvalidInput);
}

TEST(Placement, CheckReferencesRejectsBadOnes) {
  const Mesh base = test::grid(3, 3), patch = test::grid(2, 2);
  EXPECT_THROW(check_references({{0, 1, -1, {}}}, patch, base), InvalidInput);  // fewer than 2
  EXPECT_THROW(check_references({{0, 1, -1, {}}, {99, 2, -1, {}}}, patch, base), InvalidInput);
  EXPECT_THROW(check_references({{0, 1, -1, {}}, {1, 999, -1, {}}}, patch, base), InvalidInput);
  EXPECT_THROW(check_references({{0, 1, -1, {}}, {0, 2, -1, {}}}, patch, base), InvalidInput);
  EXPECT_THROW(check_references({{0, 1, -1, {}}, {1, -1, 0, {0.5, 0.6, 0.1}}}, patch, base),
               InvalidInput);
  EXPECT_THROW(check_references({{0, 1, -1, {}}, {1, -1, 99, {1, 0, 0}}}, patch, base),
               InvalidInput);
  EXPECT_NO_THROW(check_references({{0, 1, -1, {}}, {1, -1, 0, {0.2, 0.3, 0.5}}}, patch, base));
  // Surface point and seeds of a face reference.
  const Reference face_ref{1, -1, 0, {1.0 / 3, 1.0 / 3, 1.0 / 3}};
  // Face 0 of the grid is (0, 1, 5); vertex 1 is also a vertex reference.
  const auto seeds = reference_seeds(base, {face_ref, {0, 1, -1, {}}});
  EXPECT_EQ(seeds, (std::vector<int>{0, 1, 5}));
  const Eigen::Vector3d c = reference_point(base, face_ref);
  EXPECT_NEAR(c.x(), (0 + 1.0 / 3 + 1.0 / 3) / 3, 1e-12);
}

TEST(Placement, ReferenceFilesRoundTripAndBadFilesAreIoErrors) {
  const auto dir = std::filesystem::temp_directory_path() / "blend-refs-test";
  std::filesystem::create_directories(dir);
  const std::vector<Reference> refs = {{3, 7, -1, {}}, {5, -1, 2, {0.25, 0.25, 0.5}}};
  io::write_references(dir / "r.json", refs);
  const auto back = io::read_references(dir / "r.json");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].patch_vertex, 3);
  EXPECT_EQ(back[0].base_vertex, 7);
  EXPECT_EQ(back[1].base_face, 2);
  EXPECT_EQ(back[1].bary, refs[1].bary);
  {
    std::ofstream f(dir / "bad.json");
    f << R"({"references": [{"patch": 1}]})";
  }
  EXPECT_THROW(io::read_references(dir / "bad.json"), IoError);
  EXPECT_THROW(io::read_references(dir / "missing.json"), IoError);
  std::filesystem::remove_all(dir);
}
