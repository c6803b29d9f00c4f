// Mesh previews of the HTML report: exact below the budget, decimated by
// vertex clustering above it.
#include "report/preview.h"

#include <gtest/gtest.h>

#include "libblend/core/errors.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

using namespace blend;

TEST(Preview, BelowTheBudgetIsTheMeshItself) {
  const Mesh m = synth::sphere({.subdivisions = 2});
  std::vector<io::Rgb> colors(m.n_vertices(), io::Rgb{10, 20, 30});
  const auto p = report::make_preview(m, &colors, 1000000);
  EXPECT_FALSE(p.decimated);
  ASSERT_EQ(p.vertices(), int(m.n_vertices()));
  ASSERT_EQ(p.faces(), int(m.n_faces()));
  const auto P = points(m);
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(p.positions[std::size_t(3 * i + k)], float(P(i, k)));
  const MatX3i F = faces(m);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(p.indices[std::size_t(3 * f + k)], std::uint32_t(F(f, k)));
  EXPECT_EQ(p.colors[3], 10);
}

TEST(Preview, AboveTheBudgetKeepsTheShapeWithinACell) {
  const Mesh m = synth::sphere({.radius = 2.0, .subdivisions = 6});  // 81,920 faces
  std::vector<io::Rgb> colors;
  for (const auto& v : m.vertices()) colors.push_back({std::uint8_t(m.point(v)[2] > 0 ? 200 : 0), 0, 0});
  const auto p = report::make_preview(m, &colors, 5000);
  ASSERT_TRUE(p.decimated);
  EXPECT_LE(p.faces(), 5000);
  EXPECT_GT(p.faces(), 1000);  // not far below the budget
  EXPECT_EQ(p.source_faces, int(m.n_faces()));
  for (auto i : p.indices) EXPECT_LT(i, std::uint32_t(p.vertices()));
  // Every merged vertex lies within a cell of the sphere (cluster means of
  // points on it).
  for (int i = 0; i < p.vertices(); ++i) {
    const double r = std::sqrt(double(p.positions[3 * i]) * p.positions[3 * i] +
                               double(p.positions[3 * i + 1]) * p.positions[3 * i + 1] +
                               double(p.positions[3 * i + 2]) * p.positions[3 * i + 2]);
    EXPECT_NEAR(r, 2.0, p.cell) << i;
    EXPECT_LE(p.colors[3 * std::size_t(i)], 200);
  }
  // Deterministic.
  const auto q = report::make_preview(m, &colors, 5000);
  EXPECT_EQ(p.positions, q.positions);
  EXPECT_EQ(p.indices, q.indices);
}

TEST(Preview, BadArguments) {
  const Mesh m = synth::plane({.nx = 4, .ny = 4});
  std::vector<io::Rgb> few(3);
  EXPECT_THROW(report::make_preview(m, &few, 100), InvalidInput);
  EXPECT_THROW(report::make_preview(m, nullptr, 0), InvalidInput);
}
