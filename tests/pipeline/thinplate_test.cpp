// Thin-plate (paper §3.1 eq. 10, libblend/pipeline/thinplate.h): the biharmonic fill
// against analytic supports, exactness of the fixed vertices, backends,
// the split variant, the stateful solver, edge cases and a real patch.
#include "libblend/pipeline/thinplate.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <algorithm>

#include <cmath>
#include <cstdio>

#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/laplacian.h"
#include "libblend/pipeline/segment.h"
#include "libblend/synth/synth.h"
#include "libblend/core/topology.h"
#include "tests/test_support.h"

namespace blend {
namespace {

std::vector<int> mask_indices(const std::vector<std::uint8_t>& m) {
  std::vector<int> out;
  for (std::size_t i = 0; i < m.size(); ++i)
    if (m[i]) out.push_back(static_cast<int>(i));
  return out;
}

bool touches_boundary(const Mesh& mesh, const std::vector<std::uint8_t>& mask) {
  for (const auto& loop : boundary_loops(mesh))
    for (int v : loop)
      if (mask[static_cast<std::size_t>(v)]) return true;
  return false;
}

/// A flat bump patch whose ground-truth mask is |h| > 1e-9·amplitude, i.e.
/// every vertex off the plane by more than 5e-11 is free. The first seed whose
/// mask stays inside the patch.
synth::Patch tight_flat_bump(int resolution) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.mask_fraction = 1e-9;
  o.count = 1;
  o.sigma = 0.03;
  for (std::uint64_t seed = 1; seed < 50; ++seed) {
    o.patch.seed = seed;
    auto p = synth::bump_patch(o);
    if (!touches_boundary(p.mesh, p.feature_mask)) return p;
  }
  throw std::runtime_error("no seed keeps the bump inside");
}

double cylinder_distance(const Eigen::RowVector3d& p, double R) {
  // Axis parallel to y through (0, 0, −R).
  return std::abs(std::hypot(p.x(), p.z() + R) - R);
}

TEST(ThinPlate, FlatBumpWithExactSupportIsThePlane) {
  const auto p = tight_flat_bump(65);
  const auto r = thin_plate(p.mesh, mask_indices(p.feature_mask));
  const double diag = bounding_box_diagonal(p.mesh);
  const double dist = r.positions.col(2).cwiseAbs().maxCoeff();
  std::printf("[ thin-plate ] flat bump, exact support: max |z| / diag = %.3g (residual %.3g)\n",
              dist / diag, r.diagnostics.relative_residual);
  EXPECT_LE(dist, 1e-6 * diag);
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_EQ(r.mesh.n_vertices(), p.mesh.n_vertices());
  EXPECT_EQ(r.mesh.n_faces(), p.mesh.n_faces());
}

TEST(ThinPlate, FlatBumpAfterSegmentationIsNearlyPlanar) {
  // With the default segmentation the smooth set keeps the Gaussian tails
  // (|h| of a few % of the amplitude, with slope, at the detection edge); the
  // biharmonic fill continues that slope, so the plate is close to, not on,
  // the plane. Dilating the feature set moves the cut into flatter tails.
  synth::BumpOptions o;
  const auto p = synth::bump_patch(o);
  double previous = 1e300;
  for (int dilate : {0, 2, 4}) {
    SegmentOptions so;
    so.dilate = dilate;
    const auto r = thin_plate(p.mesh, segment(p.mesh, so));
    const double dist = r.positions.col(2).cwiseAbs().maxCoeff();
    std::printf("[ thin-plate ] flat bump, segmentation dilate %d: max |z| / amplitude = %.3g\n",
                dilate, dist / o.amplitude);
    EXPECT_LT(dist, previous);
    previous = dist;
    if (dilate == 0) {
      EXPECT_LE(dist, 0.15 * o.amplitude);
    }
  }
  EXPECT_LE(previous, 0.02 * o.amplitude);
}

// The default (whole) split against the analytic support: five bumps whose
// height equals their width parameter, tails reaching well into the flat
// part. The height split leaves the tails in the smooth set.
TEST(ThinPlate, DefaultSplitKeepsThePlateOnTheSupport) {
  for (int resolution : {65, 129}) {
    synth::BumpOptions o;
    o.patch.resolution = resolution;
    o.count = 5;
    o.amplitude = 0.05;
    o.sigma = 0.05;
    const auto p = synth::bump_patch(o);
    double rise[2] = {0, 0};
    int k = 0;
    SegmentOptions height;
    height.split = SplitMethod::height;
    for (const SegmentOptions& so : {height, SegmentOptions{}}) {
      const auto r = thin_plate(p.mesh, segment(p.mesh, so));
      rise[k++] = r.positions.col(2).cwiseAbs().maxCoeff() / o.amplitude;
    }
    std::printf("[ thin-plate ] 5 bumps, %d²: plate rise / height: height split %.4f, whole %.4f\n",
                resolution, rise[0], rise[1]);
    EXPECT_GT(rise[0], 0.05);   // the tails left in the smooth set lift the plate
    EXPECT_LT(rise[1], 0.01);   // captured: within 1% of the bump height
  }
}

TEST(ThinPlate, CylinderBumpStaysOnTheCylinder) {
  synth::BumpOptions o;
  o.patch.support = synth::SupportKind::cylinder;
  o.patch.support_radius = 2.0;
  const auto p = synth::bump_patch(o);
  const double R = o.patch.support_radius;
  SegmentOptions height;
  height.split = SplitMethod::height;
  for (const auto& seg : {segment(p.mesh, height), segment(p.mesh)})
  for (auto method : {ThinPlateMethod::Biharmonic, ThinPlateMethod::Split}) {
    ThinPlateOptions to;
    to.method = method;
    const auto r = thin_plate(p.mesh, seg, to);
    double plate = 0.0, patch = 0.0;
    for (Eigen::Index i = 0; i < r.positions.rows(); ++i) {
      plate = std::max(plate, cylinder_distance(r.positions.row(i), R));
      patch = std::max(patch, cylinder_distance(points(p.mesh).row(i), R));
    }
    std::printf("[ thin-plate ] cylinder R=2 (%s): max distance / R = %.3g (patch %.3g)\n",
                method == ThinPlateMethod::Biharmonic ? "biharmonic" : "split", plate / R,
                patch / R);
    EXPECT_LE(plate, 0.01 * R);
    EXPECT_LT(plate, 0.5 * patch);
  }
}

TEST(ThinPlate, SmoothVerticesDoNotMove) {
  const auto p = synth::cage_patch({});
  SegmentOptions height;
  height.split = SplitMethod::height;
  for (const auto& seg : {segment(p.mesh, height), segment(p.mesh)})
  for (auto method : {ThinPlateMethod::Biharmonic, ThinPlateMethod::Split}) {
    ThinPlateOptions to;
    to.method = method;
    const auto r = thin_plate(p.mesh, seg, to);
    const auto P = points(p.mesh);
    for (int v : seg.smooth)
      for (int k = 0; k < 3; ++k) ASSERT_EQ(r.positions(v, k), P(v, k)) << "vertex " << v;
    EXPECT_TRUE(r.positions.allFinite());
    EXPECT_GT(r.diagnostics.max_displacement, 0.5 * 0.05);  // the cage top came down
  }
}

class ThinPlateBackends : public ::testing::TestWithParam<std::string> {};

TEST_P(ThinPlateBackends, AgreeWithCholmod) {
  const auto p = tight_flat_bump(33);
  synth::BumpOptions o;
  o.patch.resolution = 33;
  o.patch.support = synth::SupportKind::sphere;
  const auto q = synth::bump_patch(o);
  const auto feature = mask_indices(q.feature_mask);
  ThinPlateOptions to;
  const auto ref = thin_plate(q.mesh, feature, to);
  to.solver = GetParam();
  const auto r = thin_plate(q.mesh, feature, to);
  const double diag = bounding_box_diagonal(q.mesh);
  EXPECT_LT((r.positions - ref.positions).cwiseAbs().maxCoeff(), 1e-7 * diag);
  EXPECT_LT(r.diagnostics.relative_residual, 1e-6);
  // Iterations are reported: 1 for a direct backend; cg needs several; the
  // multigrid at least one (this system is below its coarsest size, so it
  // is solved exactly on its one level).
  if (GetParam() == "cholmod" || GetParam() == "ldlt") {
    EXPECT_EQ(r.diagnostics.iterations, 1);
  } else if (GetParam() == "cg") {
    EXPECT_GT(r.diagnostics.iterations, 1);
  } else {
    EXPECT_GE(r.diagnostics.iterations, 1);
  }
}

// mg-pcg: algebraic multigrid on Q_ff with the [1 x y z] near-null space
// that the thin-plate hands to it.
INSTANTIATE_TEST_SUITE_P(Solvers, ThinPlateBackends,
                         ::testing::Values("cholmod", "ldlt", "cg", "mg-pcg"));

TEST(ThinPlate, MultigridFactorsSmallComponentsDirectly) {
  // A patch with several bumps: the free set is several components. With
  // the default multigrid_direct_size they are all below it, so "mg-pcg"
  // factors them directly (one iteration, cholmod's answer to rounding);
  // with 0 they are solved by the multigrid (several iterations, the
  // answer to the tolerance).
  const auto p = synth::bump_patch({.patch = {.resolution = 100}});
  const auto seg = segment(p.mesh);
  ThinPlateOptions to;
  const auto ref = thin_plate(p.mesh, seg.feature, to);
  const double diag = bounding_box_diagonal(p.mesh);
  for (const auto method : {ThinPlateMethod::Biharmonic, ThinPlateMethod::Split}) {
    to.method = method;
    const auto cholmod = thin_plate(p.mesh, seg.feature, to);
    to.solver = "mg-pcg";
    to.multigrid_direct_size = ThinPlateOptions{}.multigrid_direct_size;
    const auto direct = thin_plate(p.mesh, seg.feature, to);
    EXPECT_EQ(direct.diagnostics.iterations, 1);
    EXPECT_LT((direct.positions - cholmod.positions).cwiseAbs().maxCoeff(), 1e-12 * diag);
    to.multigrid_direct_size = 0;
    const auto mg = thin_plate(p.mesh, seg.feature, to);
    EXPECT_GT(mg.diagnostics.iterations, 1);
    EXPECT_LT((mg.positions - cholmod.positions).cwiseAbs().maxCoeff(), 1e-7 * diag);
    to = {};
  }
  EXPECT_LT((ref.positions - thin_plate(p.mesh, seg.feature, to).positions).cwiseAbs().maxCoeff(),
            1e-12 * diag);
  to.multigrid_direct_size = -1;
  EXPECT_THROW(thin_plate(p.mesh, seg.feature, to), InvalidInput);
}

TEST(ThinPlate, SplitMethodOnAFlatPatchIsThePlane) {
  const auto p = tight_flat_bump(65);
  ThinPlateOptions to;
  to.method = ThinPlateMethod::Split;
  const auto r = thin_plate(p.mesh, mask_indices(p.feature_mask), to);
  EXPECT_LE(r.positions.col(2).cwiseAbs().maxCoeff(), 1e-6 * bounding_box_diagonal(p.mesh));
}

TEST(ThinPlateSolver, FactorOnceSolveMany) {
  const auto p = synth::bump_patch({});
  const auto seg = segment(p.mesh);
  ThinPlateSolver s;
  EXPECT_FALSE(s.ready());
  EXPECT_THROW(s.solve(points(p.mesh)), SolverError);
  s.precompute(p.mesh, seg.feature);
  ASSERT_TRUE(s.ready());
  const MatX3 a = s.solve(points(p.mesh));
  // A translated constraint set gives the translated plate (L·1 = 0).
  const Eigen::RowVector3d shift(0.3, -1.0, 2.0);
  const MatX3 moved = points(p.mesh).rowwise() + shift;
  const MatX3 b = s.solve(moved);
  EXPECT_LT(((b.rowwise() - shift) - a).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_EQ(s.free().size(), seg.feature.size());
  EXPECT_EQ(s.fixed().size(), seg.smooth.size());
  EXPECT_THROW(s.solve(MatX3::Zero(3, 3)), InvalidInput);
}

TEST(ThinPlateSolver, AGivenLaplacianGivesTheSamePlate) {
  const auto p = synth::bump_patch({});
  const auto seg = segment(p.mesh);
  ThinPlateSolver own, given;
  own.precompute(p.mesh, seg.feature);
  given.precompute(p.mesh, seg.feature, {}, cotan_laplacian(p.mesh));
  EXPECT_TRUE(given.solve(points(p.mesh)) == own.solve(points(p.mesh)));
  const SparseMatrix wrong(3, 3);
  EXPECT_THROW(given.precompute(p.mesh, seg.feature, {}, wrong), InvalidInput);
}

TEST(ThinPlateErrors, EdgeCases) {
  const auto p = synth::bump_patch({.patch = {.resolution = 17}});
  const int n = static_cast<int>(p.mesh.n_vertices());
  // No feature: unchanged, with a warning.
  const auto same = thin_plate(p.mesh, std::vector<int>{});
  EXPECT_EQ(same.positions, MatX3(points(p.mesh)));
  ASSERT_EQ(same.warnings.size(), 1u);
  // Every vertex free.
  std::vector<int> all(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = i;
  EXPECT_THROW(thin_plate(p.mesh, all), InvalidInput);
  EXPECT_THROW(thin_plate(p.mesh, std::vector<int>{n}), InvalidInput);
  EXPECT_THROW(thin_plate(p.mesh, std::vector<int>{-1}), InvalidInput);
  EXPECT_THROW(thin_plate(p.mesh, std::vector<int>{3, 3}), InvalidInput);
  ThinPlateOptions bad;
  bad.solver = "nope";
  EXPECT_THROW(thin_plate(p.mesh, std::vector<int>{100}, bad), SolverError);
  bad = {};
  bad.max_residual = 0.0;
  EXPECT_THROW(thin_plate(p.mesh, std::vector<int>{100}, bad), InvalidInput);
  bad = {};
  bad.tolerance = 0.0;
  EXPECT_THROW(thin_plate(p.mesh, std::vector<int>{100}, bad), InvalidInput);
  bad = {};
  bad.num_threads = -1;
  EXPECT_THROW(thin_plate(p.mesh, std::vector<int>{100}, bad), InvalidInput);
}

TEST(ThinPlateErrors, ComponentWithoutFixedVertexIsNamed) {
  const Mesh a = test::grid(4, 4);
  const MatX3i F = faces(a);
  MatX3 V(2 * a.n_vertices(), 3);
  V.topRows(a.n_vertices()) = points(a);
  V.bottomRows(a.n_vertices()) = points(a).rowwise() + Eigen::RowVector3d(5, 0, 0);
  MatX3i F2(2 * F.rows(), 3);
  F2.topRows(F.rows()) = F;
  F2.bottomRows(F.rows()) = F.array() + static_cast<int>(a.n_vertices());
  const Mesh m = make_mesh(V, F2);
  std::vector<int> second;
  for (int i = static_cast<int>(a.n_vertices()); i < static_cast<int>(m.n_vertices()); ++i)
    second.push_back(i);
  try {
    thin_plate(m, second);
    FAIL() << "expected TopologyError";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("component 1"), std::string::npos) << e.what();
  }
  // With one fixed vertex in it, the second component is determined.
  second.pop_back();
  EXPECT_NO_THROW(thin_plate(m, second));
}

TEST(ThinPlateRealData, SeparateFeaturesAreSolvedApartForAnyThreadCount) {
  // Two far-apart caps of the bumpy cube, each of more than CHOLMOD's block
  // size (4096 unknowns): their plates are independent systems, factored
  // apart. Any thread count gives the same bits; another backend, factoring
  // the system whole, agrees.
  const auto file = test::data_file("bumpy-cube.obj");
  if (!file) GTEST_SKIP() << "bumpy-cube.obj not found (set BLEND_DATA)";
  const Mesh cube = io::read_mesh(*file);
  const auto P = points(cube);
  Eigen::Index top = 0, bottom = 0;
  P.col(2).maxCoeff(&top);
  P.col(2).minCoeff(&bottom);
  std::vector<int> feature;
  for (const Eigen::Index seed : {top, bottom}) {
    std::vector<int> cap;
    for (int k = 1; cap.size() < 4500; ++k) cap = k_ring(cube, {static_cast<int>(seed)}, k);
    feature.insert(feature.end(), cap.begin(), cap.end());
  }
  std::sort(feature.begin(), feature.end());
  ASSERT_EQ(std::adjacent_find(feature.begin(), feature.end()), feature.end()) << "caps overlap";
  std::vector<MatX3> plates;
  for (int threads : {1, 2}) {
    ThinPlateOptions o;
    o.num_threads = threads;
    plates.push_back(thin_plate(cube, feature, o).positions);
  }
  EXPECT_TRUE(plates[1] == plates[0]);
  ThinPlateOptions ldlt;
  ldlt.solver = "ldlt";
  const MatX3 peer = thin_plate(cube, feature, ldlt).positions;
  EXPECT_LT((plates[0] - peer).norm() / peer.norm(), 1e-9);
  // The bumps are gone: the plate moved the caps' vertices, not the rest.
  std::vector<std::uint8_t> free(static_cast<std::size_t>(P.rows()), 0);
  for (int v : feature) free[static_cast<std::size_t>(v)] = 1;
  double moved = 0.0;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double d = (plates[0].row(i) - P.row(i)).norm();
    if (free[static_cast<std::size_t>(i)]) moved = std::max(moved, d);
    else EXPECT_EQ(d, 0.0);
  }
  EXPECT_GT(moved, 1e-3);
}

TEST(ThinPlateRealData, BumpyCubeFacePatch) {
  const auto file = test::data_file("bumpy-cube.obj");
  if (!file) GTEST_SKIP() << "bumpy-cube.obj not found (set BLEND_DATA)";
  const Mesh cube = io::read_mesh(*file);
  // The +z face (|x|, |y| < 2 of the bevelled cube's ±2.5 face, above
  // z = 1.5): a topological disk around the face's central bump.
  const auto P = points(cube);
  const MatX3i F = faces(cube);
  std::vector<int> remap(static_cast<std::size_t>(P.rows()), -1);
  std::vector<Eigen::Vector3i> kept;
  auto inside = [&](int v) { return P(v, 2) > 1.5 && std::max(std::abs(P(v, 0)), std::abs(P(v, 1))) < 2.0; };
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (inside(F(f, 0)) && inside(F(f, 1)) && inside(F(f, 2))) kept.emplace_back(F.row(f).transpose());
  int used = 0;
  for (auto& t : kept)
    for (int k = 0; k < 3; ++k) {
      int& r = remap[static_cast<std::size_t>(t[k])];
      if (r < 0) r = used++;
      t[k] = r;
    }
  MatX3 V(used, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    if (remap[static_cast<std::size_t>(i)] >= 0) V.row(remap[static_cast<std::size_t>(i)]) = P.row(i);
  MatX3i F2(static_cast<Eigen::Index>(kept.size()), 3);
  for (std::size_t k = 0; k < kept.size(); ++k) F2.row(static_cast<Eigen::Index>(k)) = kept[k].transpose();
  const Mesh patch = make_mesh(V, F2);
  ASSERT_EQ(boundary_loops(patch).size(), 1u);
  ASSERT_EQ(connected_components(patch).count, 1);

  // Bumps counted independently: local maxima of z standing out by more than
  // a quarter of the largest height above the face's base level.
  const double base = quantile(std::vector<double>(V.col(2).data(), V.col(2).data() + V.rows()), 0.05);
  const double top = V.col(2).maxCoeff();
  int bumps = 0;
  for (int i = 0; i < used; ++i) {
    if (V(i, 2) - base < 0.25 * (top - base)) continue;
    bool is_max = true;
    for (auto vv : patch.vv_range(VH(i))) is_max = is_max && V(vv.idx(), 2) < V(i, 2);
    bool interior = !patch.is_boundary(VH(i));
    bumps += is_max && interior;
  }
  const auto seg = segment(patch);
  const auto r = thin_plate(patch, seg);
  // Planarity: distance to the least-squares plane of the plate.
  const Eigen::RowVector3d c = r.positions.colwise().mean();
  const MatX3 X = r.positions.rowwise() - c;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Eigen::MatrixXd(X), Eigen::ComputeThinV);
  const Eigen::Vector3d normal = svd.matrixV().col(2);
  const double plate_dev = (X * normal).cwiseAbs().maxCoeff();
  const double height = top - base;
  std::printf("[ real ] bumpy-cube face patch: %d vertices, %zu feature components, %d bumps "
              "counted, %zu boundary warnings; plate max distance to plane / bump height = %.3g\n",
              used, seg.components.size(), bumps, seg.warnings.size(), plate_dev / height);
  EXPECT_GT(used, 1000);
  EXPECT_EQ(static_cast<int>(seg.components.size()), bumps);
  EXPECT_LT(plate_dev, 0.35 * height);
}

}  // namespace
}  // namespace blend
