// libblend/pipeline/placement.h and io/references.h
#include "libblend/pipeline/placement.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <fstream>

#include "io/references.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/surface_tree.h"
#include "libblend/synth/synth.h"
#include "libblend/pipeline/align.h"
#include "tests/test_support.h"

using namespace blend;

namespace {
// Spread (rms, aspect) of the references' patch vertices in the xy plane.
solvers::ReferenceSpread xy_spread(const std::vector<Reference>& refs, const Mesh& patch) {
  solvers::MatX2 a(static_cast<Eigen::Index>(refs.size()), 2);
  for (size_t i = 0; i < refs.size(); ++i)
    a.row(static_cast<Eigen::Index>(i)) = points(patch).row(refs[i].patch_vertex).leftCols(2);
  return solvers::reference_spread(a);
}

// A 1 × 1 grid over [0.5, 1.5]², tilted so that its x = 0.5 edge is the
// closest to z = 0: heights 0.01 + 0.2 (x − 0.5).
Mesh tilted_patch() {
  Mesh patch = test::grid(10, 10, 1.0, 1.0);
  auto P = points(patch);
  P.col(0).array() += 0.5;
  P.col(1).array() += 0.5;
  P.col(2) = (0.01 + 0.2 * (P.col(0).array() - 0.5)).matrix();
  return patch;
}

Mesh shifted_grid(int n, double dz) {
  Mesh m = test::grid(n, n);
  points(m).col(2).array() += dz;
  return m;
}
}  // namespace

TEST(Placement, ClosestStrategyGivesTheClosestPairsWithDistinctPatchVertices) {
  // Base: flat grid; patch: a smaller grid tilted so its x = 0 edge is closest.
  const Mesh base = test::grid(20, 20, 2.0, 2.0);
  const Mesh patch = tilted_patch();
  const auto P = points(patch);
  const auto refs =
      auto_references(patch, base, {.k = 11, .strategy = ReferenceStrategy::closest});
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

TEST(Placement, SpreadReferencesLieOnTheSurfaceAndSpanTheFootprint) {
  // The same tilted patch: heights 0.01 + 0.2 (x − 0.5) over the plane z = 0.
  const Mesh base = test::grid(20, 20, 2.0, 2.0);
  const Mesh patch = tilted_patch();
  const auto P = points(patch);
  const auto refs = auto_references(patch, base, {.k = 11, .band = 0.05});
  ASSERT_EQ(refs.size(), 11u);
  std::set<int> used;
  const double band = 0.05 * std::sqrt(2.0);
  double x_max = 0.0, y_min = 1e9, y_max = -1e9;
  for (const auto& r : refs) {
    EXPECT_TRUE(used.insert(r.patch_vertex).second);
    ASSERT_GE(r.base_face, 0);  // a surface point
    const Eigen::Vector3d p = P.row(r.patch_vertex).transpose();
    const Eigen::Vector3d q = reference_point(base, r);
    // Straight below its patch vertex, within the band of the closest (0.01).
    EXPECT_NEAR((q - Eigen::Vector3d(p.x(), p.y(), 0.0)).norm(), 0.0, 1e-12);
    EXPECT_LE(p.z(), 0.01 + band + 1e-12);
    x_max = std::max(x_max, p.x());
    y_min = std::min(y_min, p.y());
    y_max = std::max(y_max, p.y());
  }
  EXPECT_NO_THROW(check_references(refs, patch, base));
  // Farthest-point sampling reaches the corners of the band: the whole
  // y range and the far x edge of the band (x − 0.5 ≤ band / 0.2).
  EXPECT_NEAR(y_min, 0.5, 1e-12);
  EXPECT_NEAR(y_max, 1.5, 1e-12);
  EXPECT_GT(x_max, 0.5 + 0.8 * band / 0.2);
  // A wider lever than the closest pairs (all on one line).
  const auto line = auto_references(patch, base, {.k = 11, .strategy = ReferenceStrategy::closest});
  EXPECT_GT(xy_spread(refs, patch).aspect, 0.3);
  EXPECT_LT(xy_spread(line, patch).aspect, 1e-6);
}

TEST(Placement, CoarseBaseGetsDistinctSurfaceReferences) {
  // A fine patch over one face of a 42-vertex sphere: every closest base
  // vertex is the same one, the surface points are not.
  const Mesh base = test::icosphere(1);
  Mesh patch = test::grid(30, 30, 0.3, 0.3);
  points(patch).col(0).array() -= 0.15;
  points(patch).col(1).array() -= 0.15;
  const Eigen::Vector3d top = points(base).row(0).transpose();  // a base vertex
  test::place(patch, top, top.normalized(), Eigen::Vector3d(1, 0, 0), 0.01);
  const auto line = auto_references(patch, base, {.strategy = ReferenceStrategy::closest});
  std::set<int> vertices;
  for (const auto& r : line) vertices.insert(r.base_vertex);
  const auto refs = auto_references(patch, base);
  // Near a vertex of a convex polytope a whole cone of points projects onto
  // the vertex itself, so a few references may share it; most do not, and
  // their base points spread over the footprint.
  std::set<std::pair<double, double>> spots;
  solvers::MatX2 targets(static_cast<Eigen::Index>(refs.size()), 2);
  for (size_t i = 0; i < refs.size(); ++i) {
    const Eigen::Vector3d q = reference_point(base, refs[i]);
    spots.insert({std::round(q.x() * 1e9), std::round(q.y() * 1e9)});
    targets.row(static_cast<Eigen::Index>(i)) = q.head<2>().transpose();
  }
  EXPECT_EQ(vertices.size(), 1u);
  EXPECT_GE(spots.size(), refs.size() / 2);
  EXPECT_GT(solvers::reference_spread(targets).rms, 0.02);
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
  // The paper's strategy refuses it too (its own check, on vertex pairs).
  try {
    auto_references(patch, base, {.strategy = ReferenceStrategy::closest});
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

namespace spread_peer {

// The spread strategy's definition, with every surface distance computed:
// the band of the closest distance (vertex order; the k closest by distance
// when fewer), then farthest-point sampling from the closest vertex.
std::vector<int> brute_force_spread(const Mesh& patch, const Mesh& base,
                                    const AutoReferenceOptions& o) {
  const SurfaceTree tree(base);
  const auto P = points(patch);
  const auto n = static_cast<std::size_t>(P.rows());
  std::vector<double> d(n);
  for (std::size_t i = 0; i < n; ++i)
    d[i] = std::sqrt(tree.squared_distance(P.row(static_cast<Eigen::Index>(i)).transpose()));
  std::size_t closest = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (d[i] < d[closest]) closest = i;
  const double top = d[closest] + o.band * bounding_box_diagonal(patch);
  std::vector<int> band;
  for (std::size_t i = 0; i < n; ++i)
    if (d[i] <= top) band.push_back(static_cast<int>(i));
  const auto k = static_cast<std::size_t>(o.k);
  if (band.size() < k) {
    std::vector<int> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<int>(i);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return d[a] < d[b]; });
    band.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k));
    std::sort(band.begin(), band.end());
  }
  std::vector<double> gap(band.size(), std::numeric_limits<double>::infinity());
  std::vector<int> picked;
  int v = static_cast<int>(closest);
  for (std::size_t r = 0; r < k; ++r) {
    picked.push_back(v);
    std::size_t far = 0;
    for (std::size_t c = 0; c < band.size(); ++c) {
      gap[c] = std::min(gap[c], (P.row(band[c]) - P.row(v)).squaredNorm());
      if (gap[c] > gap[far]) far = c;
    }
    v = band[far];
  }
  return picked;
}

}  // namespace spread_peer

TEST(Placement, SpreadReferencesEqualTheSearchOverEveryDistance) {
  // A bumpy patch over a cylinder: distances vary smoothly and the band
  // covers part of the patch, so the bounds decide most vertices unseen.
  synth::BumpOptions bo;
  bo.patch.resolution = 61;
  bo.count = 4;
  Mesh patch = synth::bump_patch(bo).mesh;
  auto P = points(patch);
  const Eigen::RowVector3d c = P.colwise().mean();
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double u = P(i, 0) - c.x(), v = P(i, 1) - c.y(), h = P(i, 2);
    P.row(i) << 1.02 + h, u, v + 1.5;  // tangent to the cylinder of radius 1 at x = 1
  }
  synth::CylinderOptions co;
  co.radius = 1.0;
  co.height = 3.0;
  co.n_around = 200;
  co.n_along = 120;
  const Mesh base = synth::cylinder(co);
  for (double band : {0.05, 0.01, 1e-6}) {
    const AutoReferenceOptions o{.k = 20, .band = band};
    const auto refs = auto_references(patch, base, o);
    const auto expected = spread_peer::brute_force_spread(patch, base, o);
    ASSERT_EQ(refs.size(), expected.size()) << "band " << band;
    for (std::size_t r = 0; r < refs.size(); ++r)
      EXPECT_EQ(refs[r].patch_vertex, expected[r]) << "band " << band << ", reference " << r;
  }
}
