// libblend/pipeline/mapping.h
#include "libblend/pipeline/mapping.h"

#include <gtest/gtest.h>

#include <cmath>

#include "libblend/core/errors.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

using namespace blend;

TEST(Mapping, LiftsOntoAnIsometricallyFlattenedCylinder) {
  // Region: a piece of a cylinder of radius R with its exact unrolled UV.
  const double R = 2.0;
  const int nu = 30, nv = 10;
  MatX3 X((nu + 1) * (nv + 1), 3);
  MatX2 UV((nu + 1) * (nv + 1), 2);
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const double u = -1.0 + 2.0 * i / nu, v = 1.0 * j / nv;
      UV.row(j * (nu + 1) + i) << u, v;
      X.row(j * (nu + 1) + i) << R * std::sin(u / R), v, R * std::cos(u / R);
    }
  const MatX3i F = faces(test::grid(nu, nv));
  // Query points on a smaller grid.
  MatX2 Q(50, 2);
  for (int k = 0; k < 50; ++k) Q.row(k) << -0.9 + 1.8 * (k % 10) / 9.0, 0.1 + 0.8 * (k / 10) / 4.0;
  const auto r = map_barycentric(Q, UV, F, X);
  ASSERT_TRUE(r.complete());
  for (int k = 0; k < 50; ++k) {
    // On the chordal surface: within the tessellation error of the cylinder.
    const double rad = std::hypot(r.positions(k, 0), r.positions(k, 2));
    const double h = 2.0 / nu;  // edge length along u
    EXPECT_LE(R - rad, h * h / (8 * R) + 1e-12);
    EXPECT_GE(R - rad, -1e-12);
    EXPECT_NEAR(r.positions(k, 1), Q(k, 1), 1e-12);
    EXPECT_NEAR(std::atan2(r.positions(k, 0), r.positions(k, 2)) * R, Q(k, 0), 1e-3);
  }
  EXPECT_NO_THROW(require_complete(r));
}

TEST(Mapping, OutsideVerticesAreListedAndRequireCompleteSaysHowMany) {
  const Mesh g = test::grid(4, 4);
  const MatX2 UV = points(g).leftCols<2>();
  MatX2 Q(3, 2);
  Q << 0.5, 0.5, 1.5, 0.5, -0.2, 0.1;
  const auto r = map_barycentric(Q, UV, faces(g), points(g));
  EXPECT_EQ(r.outside, (std::vector<int>{1, 2}));
  EXPECT_TRUE(std::isnan(r.positions(1, 0)));
  try {
    require_complete(r);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("2 thin-plate vertices"), std::string::npos);
  }
  MatX2 bad = Q;
  bad(0, 0) = std::nan("");
  EXPECT_THROW(map_barycentric(bad, UV, faces(g), points(g)), InvalidInput);
}
