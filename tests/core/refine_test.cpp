// Longest-edge midpoint bisection of selected faces (libblend/core/refine.h).
#include "libblend/core/refine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

namespace blend {
namespace {

long euler(const Mesh& m) {
  return static_cast<long>(m.n_vertices()) - static_cast<long>(m.n_edges()) +
         static_cast<long>(m.n_faces());
}

}  // namespace

TEST(Refine, SelectedFacesEndWithNoLongEdgeAndTheRestIsUntouched) {
  Mesh m = test::grid(8, 8);  // unit square, spacing 1/8
  const Mesh before = m;
  const std::size_t nf = m.n_faces();
  // Select the faces left of x = 0.5.
  std::vector<char> sel(nf, 0);
  for (auto f : m.faces()) {
    double x = 0;
    for (auto v : m.fv_range(f)) x += m.point(v)[0] / 3;
    sel[static_cast<size_t>(f.idx())] = x < 0.5;
  }
  int splits = 0;
  const double e = 0.03;
  const BisectResult r = bisect_long_edges(
      m, e, 100000, [&](FH f) { return sel[static_cast<size_t>(f.idx())] != 0; },
      [&](const EdgeSplit& s) {
        ++splits;
        EXPECT_EQ(s.around.size(), s.faces[1].is_valid() && s.faces[0].is_valid() ? 4u : 2u);
        const char inherit[2] = {s.faces[0].is_valid() ? sel[static_cast<size_t>(s.faces[0].idx())] : char(0),
                                 s.faces[1].is_valid() ? sel[static_cast<size_t>(s.faces[1].idx())] : char(0)};
        sel.resize(m.n_faces(), 0);
        for (size_t k = 0; k < s.around.size(); ++k) {
          bool has = false;
          for (auto v : m.fv_range(s.around[k])) has = has || v == s.opposite[s.side[k]];
          EXPECT_TRUE(has);  // each new face holds the opposite vertex of the face it came from
          sel[static_cast<size_t>(s.around[k].idx())] = inherit[s.side[k]];
        }
      });
  EXPECT_FALSE(r.limit_reached);
  EXPECT_EQ(r.vertices_added, splits);
  EXPECT_GT(splits, 100);
  EXPECT_EQ(m.n_vertices(), before.n_vertices() + static_cast<size_t>(splits));
  EXPECT_EQ(euler(m), euler(before));
  for (auto f : m.faces()) {
    if (!sel[static_cast<size_t>(f.idx())]) continue;
    for (auto h : m.fh_range(f)) EXPECT_LE(m.calc_edge_length(h), e);
  }
  // Old vertices keep index and place; everything stays on the plane z = 0
  // and the area is unchanged.
  for (auto v : before.vertices()) EXPECT_EQ(m.point(v), before.point(v));
  for (auto v : m.vertices()) EXPECT_EQ(m.point(v)[2], 0.0);
  EXPECT_NEAR(surface_area(m), surface_area(before), 1e-12);
  // Faces right of x = 0.5 beyond one ring of the cut keep their longest edge.
  double longest_right = 0;
  for (auto f : m.faces()) {
    double x = 1;
    for (auto v : m.fv_range(f)) x = std::min(x, double(m.point(v)[0]));
    if (x > 0.7)
      for (auto h : m.fh_range(f)) longest_right = std::max(longest_right, m.calc_edge_length(h));
  }
  EXPECT_NEAR(longest_right, std::sqrt(2.0) / 8, 1e-12);
  // Longest-edge propagation: every face, refined or a neighbour of the
  // refined part, is still a right isosceles triangle (smallest angle 45°);
  // a split across a neighbour's short edge would leave a sliver.
  double smallest = 180.0;
  for (auto f : m.faces()) {
    Mesh::Point p[3];
    int k = 0;
    for (auto v : m.fv_range(f)) p[k++] = m.point(v);
    for (int i = 0; i < 3; ++i) {
      const auto u = (p[(i + 1) % 3] - p[i]).normalized(), w = (p[(i + 2) % 3] - p[i]).normalized();
      smallest = std::min(smallest, std::acos(std::clamp(double(u | w), -1.0, 1.0)) * 180.0 / M_PI);
    }
  }
  EXPECT_GT(smallest, 44.99);
}

TEST(Refine, TheCapStopsBeforeItAndBadArgumentsAreRefused) {
  Mesh m = test::grid(4, 4);
  const BisectResult r = bisect_long_edges(m, 1e-3, 10, [](FH) { return true; });
  EXPECT_TRUE(r.limit_reached);
  EXPECT_EQ(r.vertices_added, 10);
  EXPECT_EQ(m.n_vertices(), 25u + 10u);
  EXPECT_THROW(bisect_long_edges(m, 0.0, 10, [](FH) { return true; }), InvalidInput);
  EXPECT_THROW(bisect_long_edges(m, std::nan(""), 10, [](FH) { return true; }), InvalidInput);
  EXPECT_THROW(bisect_long_edges(m, 0.1, -1, [](FH) { return true; }), InvalidInput);
  // Nothing selected: nothing split.
  Mesh n = test::grid(4, 4);
  EXPECT_EQ(bisect_long_edges(n, 1e-3, 10, [](FH) { return false; }).vertices_added, 0);
}

}  // namespace blend
