// libblend/pipeline/transfer.h: the whole pipeline (segment → thin-plate → fit →
// reconstruct) on analytic bases and on real meshes, for every method.
#include "libblend/pipeline/transfer.h"

#include <gtest/gtest.h>

#include <tuple>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sys/wait.h>

#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/analysis/metrics.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/region.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

// The example plugin, registered exactly as the blend program does it.
#include "examples/laplacian_coords_method.h"

using namespace blend;

namespace {
[[maybe_unused]] const bool kExamplesRegistered =
    (blend::examples::register_laplacian_coords_method(), true);
}  // namespace
using blend::test::place;

namespace {

const std::vector<std::string> kMethods = {"arap", "biharmonic", "lattice"};

// Kabsch: largest distance between B and the best rigid motion of A.
double rigid_max_residual(const MatX3& A, const MatX3& B) {
  const Eigen::RowVector3d ca = A.colwise().mean(), cb = B.colwise().mean();
  const MatX3 a = A.rowwise() - ca, b = B.rowwise() - cb;
  const Eigen::Matrix3d H = a.transpose() * b;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  const MatX3 ra = a * R.transpose();
  return (ra - b).rowwise().norm().maxCoeff();
}

// Bumps at least 6σ from the patch boundary (the first seed that gives
// them), so that no feature touches the boundary.
synth::Patch flat_bumps(int resolution, double amplitude = 0.06, double sigma = 0.04,
                        int count = 3) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.size = 1.0;
  o.count = count;
  o.amplitude = amplitude;
  o.sigma = sigma;
  synth::Patch p = test::interior_bump_patch(o, 6.0);
  // Compact bumps: heights below the mask threshold are exactly 0, so the
  // support (and the thin-plate) is exactly flat outside the features.
  auto X = points(p.mesh);
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    if (!p.feature_mask[static_cast<size_t>(i)]) {
      X(i, 2) = 0.0;
      p.height[static_cast<size_t>(i)] = 0.0;
    }
  return p;
}


// Largest tilt (degrees) and relative height error of the transferred bumps
// of a patch placed on the cylinder x² + y² = R² (z along the axis): each
// bump's apex is the centre's barycentric point on P′, its foot the same on
// 𝒫′; at rest apex − foot is along the support normal.
std::pair<double, double> bump_errors(const synth::Patch& p, const TransferResult& r, double R) {
  const MatX3 Pp = points(r.blended);
  const MatX3 Fp = points(r.fit.fitted);
  const MatX3i F = faces(p.mesh);
  double tmax = 0.0, hmax = 0.0;
  for (const auto& f : p.features) {
    // The rest face holding the bump centre, and its barycentric weights:
    // apex = those weights on P′, base point = the same on 𝒫′ (the point of
    // the fitted thin-plate under the centre). At rest apex − base is
    // exactly along the support normal.
    int face = -1;
    Eigen::Vector3d w;
    for (Eigen::Index t = 0; t < F.rows() && face < 0; ++t) {
      const Eigen::Vector2d a = p.uv.row(F(t, 0)), b = p.uv.row(F(t, 1)), c = p.uv.row(F(t, 2));
      const Eigen::Vector2d e0 = b - a, e1 = c - a, q = f.center - a;
      const double den = e0.x() * e1.y() - e1.x() * e0.y();
      const double l1 = (q.x() * e1.y() - e1.x() * q.y()) / den;
      const double l2 = (e0.x() * q.y() - q.x() * e0.y()) / den;
      if (l1 >= 0 && l2 >= 0 && l1 + l2 <= 1) face = static_cast<int>(t), w = {1 - l1 - l2, l1, l2};
    }
    if (face < 0) {
      ADD_FAILURE() << "no face holds a bump centre";
      continue;
    }
    Eigen::RowVector3d apex = Eigen::RowVector3d::Zero(), foot = Eigen::RowVector3d::Zero();
    double h0 = 0.0;
    for (int k = 0; k < 3; ++k) {
      apex += w[k] * Pp.row(F(face, k));
      foot += w[k] * Fp.row(F(face, k));
      h0 += w[k] * p.height[static_cast<size_t>(F(face, k))];
    }
    const Eigen::Vector3d normal = Eigen::Vector3d(foot.x(), foot.y(), 0).normalized();
    const Eigen::Vector3d axis = (apex - foot).transpose();
    const double tilt = std::acos(std::clamp(axis.normalized().dot(normal), -1.0, 1.0)) * 180 / M_PI;
    const double h = std::hypot(apex.x(), apex.y()) - R;
    tmax = std::max(tmax, tilt);
    hmax = std::max(hmax, std::abs(h - h0) / h0);
  }
  return {tmax, hmax};
}

struct BumpAxis {
  double tilt_deg = 0.0;       ///< angle(apex − base centroid, base normal)
  double height = 0.0;         ///< apex height above the base surface
  double rest_height = 0.0;    ///< apex height above the rest support
};

}  // namespace

// Flat bump patch → plane: P′ is a rigid motion of P, for every method.
TEST(Transfer, FlatPatchOntoAPlaneIsRigidForEveryMethod) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 61, .ny = 61});
  synth::Patch p = flat_bumps(33);
  auto X = points(p.mesh);
  X.col(0).array() += 0.1;
  X.col(1).array() -= 0.2;
  X.col(2).array() += 0.02;
  const double size = bounding_box_diagonal(p.mesh);
  auto names = kMethods;
  names.push_back("laplacian-coords");
  for (const auto& m : names) {
    TransferOptions o;
    o.reconstruct.method = m;
    // Two rings of dilation: every vertex with visible height is a feature,
    // so the thin-plate is exactly flat and its fit onto the plane rigid.
    o.segment.dilate = 2;
    const TransferResult r = transfer(p.mesh, base, {}, o);
    const double res = rigid_max_residual(MatX3(points(p.mesh)), MatX3(points(r.blended)));
    RecordProperty("rigid_max_over_size_" + m, std::to_string(res / size));
    std::printf("plane rigid: %-17s max residual / size = %.3e\n", m.c_str(), res / size);
    if (m == "laplacian-coords") {
      // Plain Laplacian coordinates are only translation-invariant; the
      // fit's in-plane rotation turns their δ. Sensible, not rigid.
      EXPECT_LT(res, 0.1 * size) << m;
    } else {
      EXPECT_LE(res, 1e-6 * size) << m;
    }
    EXPECT_EQ(r.reconstruction.flipped_smooth_faces, 0) << m;
  }
}

// With two threads the parallel local steps split their work and the
// parameterizations compute their starts alongside their global systems:
// the same computations, so the same bits as one thread.
TEST(Transfer, ResultDoesNotDependOnTheThreadCount) {
  const Mesh base = synth::cylinder({.radius = 1.0, .height = 3.0, .n_around = 128, .n_along = 64});
  synth::Patch p = flat_bumps(25);
  place(p.mesh, {1.0, 0.0, 1.5}, {1, 0, 0}, {0, 1, 0}, 0.01);
  TransferOptions one, two;
  one.num_threads = 1;
  two.num_threads = 2;
  const TransferResult a = transfer(p.mesh, base, {}, one);
  const TransferResult b = transfer(p.mesh, base, {}, two);
  EXPECT_GT(b.seconds.reconstruct_prepare, 0.0);
  // The method is prepared beside the fit: within the wall time from the
  // fit's start to the end.
  EXPECT_LE(b.seconds.reconstruct_prepare,
            b.seconds.total - b.seconds.validate - b.seconds.segment - b.seconds.thin_plate);
  // A reconstruction of a preparation prepares the method itself.
  const TransferResult c = reconstruct(prepare_transfer(p.mesh, base, {}, two), two.reconstruct);
  EXPECT_LE(c.seconds.reconstruct_prepare, c.seconds.reconstruct);
  EXPECT_EQ(MatX3(points(c.blended)), MatX3(points(b.blended)));
  EXPECT_EQ(MatX3(points(a.fit.fitted)), MatX3(points(b.fit.fitted)));
  EXPECT_EQ(MatX3(points(a.blended)), MatX3(points(b.blended)));
  EXPECT_EQ(a.reconstruction.iterations, b.reconstruction.iterations);
}

/// A method whose prepare() always fails.
class FailingPrepare final : public ReconstructionMethod {
 public:
  std::string name() const override { return "test-failing-prepare"; }
  void prepare(const ReconstructionSetup&, const ReconstructOptions&) override {
    throw SolverError("the test method refuses to prepare");
  }
  MethodOutput deform(const ReconstructionProblem&, const ReconstructOptions&) override {
    throw SolverError("the test method refuses to deform");
  }
};

// transfer() prepares the method beside the fit: its error surfaces where
// the reconstruction starts, and an error of the fit still comes first.
TEST(Transfer, ThePreparationsErrorComesAfterTheFitsOwn) {
  register_reconstruction_method("test-failing-prepare",
                                 [] { return std::make_unique<FailingPrepare>(); });
  const Mesh base = synth::cylinder({.radius = 1.0, .height = 3.0, .n_around = 128, .n_along = 64});
  synth::Patch p = flat_bumps(25);
  place(p.mesh, {1.0, 0.0, 1.5}, {1, 0, 0}, {0, 1, 0}, 0.01);
  TransferOptions o;
  o.reconstruct.method = "test-failing-prepare";
  try {
    (void)transfer(p.mesh, base, {}, o);
    ADD_FAILURE() << "the failing preparation was not reported";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("refuses to prepare"), std::string::npos) << e.what();
  }
  // References the region cannot join: the fit fails, and its error wins.
  o.fit.region.method = RegionMethod::Rings;
  o.fit.region.rings = 1;
  o.fit.max_growths = 0;
  const int far = static_cast<int>(p.mesh.n_vertices()) - 1;
  try {
    (void)transfer(p.mesh, base, {{0, 0, -1, {}}, {far, 4000, -1, {}}}, o);
    ADD_FAILURE() << "the fit did not fail";
  } catch (const std::exception& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find("refuses to prepare"), std::string::npos) << what;
    EXPECT_NE(what.find("region"), std::string::npos) << what;
  }
  EXPECT_TRUE(unregister_reconstruction_method("test-failing-prepare"));
}

// Flat bump patch → cylinder (radius ≈ 6.7× the bump radius): ARAP keeps each
// bump's axis along the cylinder's normal; biharmonic tilts it (figure 14).
TEST(Transfer, BumpAxesFollowTheCylinderNormalWithArap) {
  const double R = 0.75;
  const Mesh base = synth::cylinder({.radius = R, .height = 3.0, .n_around = 256, .n_along = 128});
  synth::Patch p = flat_bumps(49);
  const MatX3 rest = points(p.mesh);
  place(p.mesh, {R, 0.0, 1.5}, {1, 0, 0}, {0, 1, 0}, 0.01);
  std::map<std::string, double> max_tilt, max_height_err;
  for (const auto& m : std::vector<std::string>{"arap", "biharmonic", "lattice", "laplacian-coords"}) {
    TransferOptions o;
    o.reconstruct.method = m;
    o.reconstruct.arap.tolerance = 1e-8;
    o.reconstruct.arap.max_iterations = 500;
    const TransferResult r = transfer(p.mesh, base, {}, o);
    ASSERT_EQ(r.segmentation.components.size(), 3u) << m;
    EXPECT_EQ(r.reconstruction.flipped_smooth_faces, 0) << m;
    const auto [tmax, hmax] = bump_errors(p, r, R);
    max_tilt[m] = tmax;
    max_height_err[m] = hmax;
    RecordProperty("max_tilt_deg_" + m, std::to_string(tmax));
    RecordProperty("max_height_error_" + m, std::to_string(hmax));
    std::printf("cylinder R=%.2f: %-17s max tilt %.2f deg, max rel. height error %.1f%%, %d it\n",
                R, m.c_str(), tmax, 100 * hmax, r.reconstruction.iterations);
  }
  EXPECT_LT(max_tilt["arap"], 2.0);
  EXPECT_GT(max_tilt["biharmonic"], 2.0 * max_tilt["arap"]);
  // The lattice (8% of the interior vertices) interpolates rotations over
  // coarse triangles about as wide as a bump: about 2.7° here, between the two.
  EXPECT_LT(max_tilt["lattice"], 5.0);
  EXPECT_LT(max_tilt["lattice"], 0.5 * max_tilt["biharmonic"]);
  for (const auto& [m, e] : max_height_err) EXPECT_LT(e, 0.25) << m;
}

namespace {

// Long-tailed bumps: height = width parameter = 0.05, Gaussian tails far into
// the flat part, every bump's tail inside the patch (its centre at least 4σ
// from the boundary, where the tail is below 0.04% of the peak).
synth::Patch long_tailed_bumps(int resolution) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.size = 1.0;
  o.count = 4;
  o.amplitude = 0.05;
  o.sigma = 0.05;
  return test::interior_bump_patch(o, 4.0);
}

// The previous defaults: one height refinement at 2% of the peak, and ARAP
// holding only the smooth vertices.
TransferOptions core_split_options() {
  TransferOptions t;
  t.segment.split = SplitMethod::height;
  t.reconstruct.tail_anchor_fraction = 0.0;
  return t;
}

}  // namespace

// Onto a plane: with the defaults the tallest bump keeps its analytic height
// within 2%; the height split leaves the tail in the thin-plate, which the
// reconstruction then holds flat, and loses more.
TEST(Transfer, LongTailedBumpsKeepTheirHeightOnAPlane) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 121, .ny = 121});
  for (int resolution : {49, 65}) {
    const synth::Patch p = long_tailed_bumps(resolution);
    const double peak = *std::max_element(p.height.begin(), p.height.end());
    double err[2] = {0, 0};
    int k = 0;
    for (const TransferOptions& t : {core_split_options(), TransferOptions{}}) {
      const TransferResult r = transfer(p.mesh, base, {}, t);
      err[k++] = std::abs(points(r.blended).col(2).maxCoeff() - peak) / peak;
    }
    std::printf("long-tailed bumps %d² onto a plane: tallest bump's height error: height split "
                "%.2f%%, defaults %.2f%%\n", resolution, 100 * err[0], 100 * err[1]);
    RecordProperty("height_error_" + std::to_string(resolution), std::to_string(err[1]));
    EXPECT_LT(err[1], 0.02);
    EXPECT_GT(err[0], 2 * err[1]);
  }
}

// Onto a cylinder of radius 1.5 (the patch spans 38° of it): with the
// defaults every bump keeps its height above the cylinder within 2% and stays
// upright within 2° (ARAP). With the height split and ARAP holding only the
// smooth vertices the bumps sink: the tail left in the thin-plate, and the
// rigid footprint's sagitta.
TEST(Transfer, LongTailedBumpsKeepTheirHeightAndStayUprightOnACylinder) {
  const double R = 1.5;
  const Mesh base = synth::cylinder({.radius = R, .height = 3.0, .n_around = 256, .n_along = 128});
  for (int resolution : {49, 65}) {
    synth::Patch p = long_tailed_bumps(resolution);
    place(p.mesh, {R, 0.0, 1.5}, {1, 0, 0}, {0, 1, 0}, 0.01);
    std::pair<double, double> e[2];
    int k = 0;
    for (const TransferOptions& t : {core_split_options(), TransferOptions{}})
      e[k++] = bump_errors(p, transfer(p.mesh, base, {}, t), R);
    std::printf("long-tailed bumps %d² onto a cylinder R=%.1f: height split, paper ARAP: tilt "
                "%.2f deg, height error %.2f%%; defaults: tilt %.2f deg, height error %.2f%%\n",
                resolution, R, e[0].first, 100 * e[0].second, e[1].first, 100 * e[1].second);
    RecordProperty("height_error_" + std::to_string(resolution), std::to_string(e[1].second));
    RecordProperty("tilt_deg_" + std::to_string(resolution), std::to_string(e[1].first));
    EXPECT_LT(e[1].second, 0.02);
    EXPECT_LT(e[1].first, 2.0);
    EXPECT_GT(e[0].second, 0.04);
  }
}

// An all-feature patch with ground truth: fractal noise covering the whole
// patch (three quarters of it feature), flat, onto cylinders. The truth is
// every vertex's rest height, now above the cylinder. The paper's ARAP holds
// only the boundary band, and its one rigid piece sinks below the surface:
// it keeps the height worse than biharmonic, the order the real all-feature
// patches show (docs/metrics.md). Holding the tails at the carried detail
// reverses it. The local-frame shape error ranks the three the same way.
TEST(Transfer, AllFeatureNoisePatchKeepsItsHeightOnACylinder) {
  for (double R : {0.75, 1.5}) {
    const Mesh base = synth::cylinder({.radius = R, .height = 3.0, .n_around = 256, .n_along = 128});
    for (int res : {49, 65}) {
      synth::NoiseOptions no;
      no.patch.resolution = res;
      no.amplitude = 0.03;
      synth::Patch p = synth::noise_patch(no);
      const MatX3 rest = points(p.mesh);
      const double hmax = rest.col(2).cwiseAbs().maxCoeff();
      place(p.mesh, {R, 0.0, 1.5}, {1, 0, 0}, {0, 1, 0}, 0.01);
      double err[3], shape[3];
      for (int k = 0; k < 3; ++k) {
        TransferOptions t;
        if (k == 1) t.reconstruct.tail_anchor_fraction = 0.0;
        if (k == 2) t.reconstruct.method = "biharmonic";
        const TransferResult r = transfer(p.mesh, base, {}, t);
        const MatX3 X = points(r.blended);
        double s = 0.0;
        for (Eigen::Index i = 0; i < X.rows(); ++i) {
          const double e = std::hypot(X(i, 0), X(i, 1)) - R - rest(i, 2);
          s += e * e;
        }
        err[k] = std::sqrt(s / static_cast<double>(X.rows())) / hmax;
        shape[k] = measure_distortion(p.mesh, r.thin_plate.mesh, r.blended, r.fit.fitted,
                                      r.segmentation).shape_rms;
      }
      std::printf("noise %d² onto R=%.2f: height RMS error / peak: arap %.4f, paper arap %.4f, "
                  "biharmonic %.4f; shape_rms %.4f, %.4f, %.4f\n",
                  res, R, err[0], err[1], err[2], shape[0], shape[1], shape[2]);
      EXPECT_GT(err[1], 1.3 * err[2]);  // the flip
      EXPECT_LT(err[0], 0.7 * err[2]);  // reversed
      EXPECT_LT(shape[0], shape[2]);
    }
  }
}

TEST(Transfer, ErrorsNameTheirStage) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 31, .ny = 31});
  // A flat patch: the segmentation finds no feature.
  Mesh flat = test::grid(10, 10);
  points(flat).col(2).array() += 0.01;
  try {
    transfer(flat, base);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()).rfind("segment: ", 0), 0u) << e.what();
  }
  synth::Patch p = flat_bumps(33, 0.06, 0.04, 1);
  points(p.mesh).col(2).array() += 0.01;
  TransferOptions o;
  o.reconstruct.method = "no-such-method";
  try {
    transfer(p.mesh, base, {}, o);
    FAIL();
  } catch (const InvalidOption& e) {
    // Found before any stage runs, named by the option's path, listing the
    // registered methods (the plug-in too).
    EXPECT_EQ(e.option(), "reconstruct.method");
    EXPECT_NE(std::string(e.what()).find("laplacian-coords"), std::string::npos) << e.what();
  }
  try {
    transfer(p.mesh, base, {{0, 5, -1, {}}});
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()).rfind("placement: ", 0), 0u) << e.what();
  }
  // A NaN patch: the validation names the patch.
  Mesh bad = p.mesh;
  bad.point(VH(3))[0] = std::nan("");
  try {
    transfer(bad, base);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()).rfind("patch", 0), 0u) << e.what();
  }
}

// ---------------------------------------------------------------------------
// Real data: a disk of bumpy-cube.obj onto fandisk.obj and onto a blade.
// ---------------------------------------------------------------------------

namespace {

// A geodesic disk around the centre of the cube's +x face, scaled to
// `diameter` and moved to the origin, facing +z.
Mesh bumpy_cube_disk(const Mesh& cube, double radius_fraction, double diameter) {
  const auto V = points(cube);
  const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  const Eigen::RowVector3d q(hi.x(), 0.5 * (lo.y() + hi.y()), 0.5 * (lo.z() + hi.z()));
  int seed = 0;
  (V.rowwise() - q).rowwise().squaredNorm().minCoeff(&seed);
  RegionOptions ro;
  ro.method = RegionMethod::Geodesic;
  ro.radius = radius_fraction * (hi.y() - lo.y());
  Region reg = extract_region(cube, {seed}, ro);
  Mesh m = reg.mesh;
  auto X = points(m);
  const MatX3 N = vertex_normals(m);
  const Eigen::Vector3d n = N.colwise().sum().normalized().transpose();
  const Eigen::RowVector3d c = X.colwise().mean();
  // Rotate n to +z.
  const Eigen::Matrix3d Rz = Eigen::Quaterniond::FromTwoVectors(n, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double s = diameter / (2 * ro.radius);
  X = ((X.rowwise() - c) * Rz.transpose()) * s;
  // Put the lowest support height (the face plane, below the bumps) at z = 0.
  double zmin = X.col(2).minCoeff();
  X.col(2).array() -= zmin;
  return m;
}

// Base vertex on a smooth, gently curved part: the one whose normals within
// geodesic radius r deviate least, among every `stride`-th vertex.
int smooth_base_vertex(const Mesh& base, double r, int stride) {
  const MatX3 N = vertex_normals(base);
  int best = 0;
  double best_dev = 1e9;
  for (int v = 0; v < static_cast<int>(base.n_vertices()); v += stride) {
    const auto d = edge_geodesic_distance(base, {v}, r);
    double dev = 0.0;
    for (size_t u = 0; u < d.size(); ++u)
      if (std::isfinite(d[u])) dev = std::max(dev, 1.0 - N.row(v).dot(N.row(static_cast<Eigen::Index>(u))));
    if (dev < best_dev) best_dev = dev, best = v;
  }
  return best;
}

void real_data_run(const Mesh& patch_rest, const Mesh& base, int at, const std::string& label) {
  const MatX3 N = vertex_normals(base);
  const Eigen::Vector3d n = N.row(at).transpose();
  const Eigen::Vector3d x = points(base).row(at).transpose();
  const Eigen::Vector3d t = std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  for (const auto& m : std::vector<std::string>{"arap", "biharmonic", "lattice", "laplacian-coords"}) {
    Mesh patch = patch_rest;
    place(patch, x, n, t, 0.01 * bounding_box_diagonal(patch));
    TransferOptions o;
    o.reconstruct.method = m;
    // The cube is covered with bumps: the median score is ~0.46.
    o.segment.threshold = 0.5;
    const TransferResult r = transfer(patch, base, {}, o);
    const MatX3 Pp = points(r.blended);
    EXPECT_TRUE(Pp.allFinite()) << label << " " << m;
    EXPECT_EQ(r.reconstruction.flipped_smooth_faces, 0) << label << " " << m;
    const auto& rec = r.reconstruction;
    std::printf("%s %-17s: %zu vertices, %zu features in %zu components, %d it (%s), flipped "
                "smooth %d all %d, max detail/diag %.3f, blend %s (%zu comps), %.2f s\n",
                label.c_str(), m.c_str(), static_cast<size_t>(patch.n_vertices()),
                r.segmentation.feature.size(), r.segmentation.components.size(), rec.iterations,
                rec.converged ? "converged" : "not converged", rec.flipped_smooth_faces,
                rec.flipped_faces, rec.max_detail, rec.blend.applied ? "applied" : "no",
                rec.blend.faded_components.size(), r.seconds.total);
    ::testing::Test::RecordProperty(label + "_" + m + "_flipped_faces", rec.flipped_faces);
    ::testing::Test::RecordProperty(label + "_" + m + "_seconds", std::to_string(r.seconds.total));
  }
}

}  // namespace

TEST(Transfer, BumpyCubeDiskOntoFandiskAndBladeWithEveryMethod) {
  const auto cube_file = test::data_file("bumpy-cube.obj");
  const auto fandisk_file = test::data_file("fandisk.obj");
  if (!cube_file || !fandisk_file) GTEST_SKIP() << "bumpy-cube.obj / fandisk.obj not found";
  const Mesh cube = io::read_mesh(*cube_file);
  const Mesh fandisk = io::read_mesh(*fandisk_file);
  // Fandisk: a disk of diameter 0.8 on its smoothest region.
  const Mesh disk = bumpy_cube_disk(cube, 0.3, 0.8);
  ASSERT_GT(disk.n_vertices(), 300u);
  ASSERT_LT(disk.n_vertices(), 5000u);
  real_data_run(disk, fandisk, smooth_base_vertex(fandisk, 0.6, 7), "fandisk");
  // Blade: the same disk scaled to 0.3 chord, on the suction side at mid-span.
  const synth::BladeOptions bo;
  const Mesh blade = synth::blade(bo);
  Mesh small = disk;
  points(small) *= 0.3 / 0.8;
  const int k = (bo.n_span - 1) / 2, N2 = bo.n_around / 2;
  real_data_run(small, blade, k * bo.n_around + N2 / 2, "blade");
}

// The blend program end to end: the plugin method by name, a report with
// per-stage seconds and diagnostics, the optional outputs.
TEST(Transfer, CommandLineRunsThePluginAndWritesAReport) {
  namespace fs = std::filesystem;
  const fs::path exe = fs::path(BLEND_BINARY_DIR) / "experiments" / "blend";
  if (!fs::exists(exe)) GTEST_SKIP() << "blend program not built";
  const fs::path dir = fs::path(BLEND_BINARY_DIR) / "transfer_test_out";
  fs::create_directories(dir);
  synth::Patch p = flat_bumps(25);
  points(p.mesh).col(2).array() += 0.01;
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 41, .ny = 41});
  io::write_mesh(p.mesh, dir / "patch.ply");
  io::write_mesh(base, dir / "base.ply");
  const std::string cmd = exe.string() + " -q transfer --patch " + (dir / "patch.ply").string() +
                          " --base " + (dir / "base.ply").string() + " --auto-refs 12" +
                          " --method laplacian-coords --param detail_scale=1 --solver ldlt --out " +
                          (dir / "out.ply").string() + " --report " + (dir / "r.json").string() +
                          " --fitted-out " + (dir / "fitted.ply").string() +
                          " --segmentation-out " + (dir / "seg.ply").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(dir / "r.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["program"], "blend");
  EXPECT_EQ(j["options"]["reconstruct"]["method"], "laplacian-coords");
  EXPECT_EQ(j["options"]["reconstruct"]["parameters"]["detail_scale"], 1.0);
  EXPECT_EQ(j["diagnostics"]["reconstruct"]["method"], "laplacian-coords");
  EXPECT_EQ(j["diagnostics"]["reconstruct"]["flipped_smooth_faces"], 0);
  EXPECT_EQ(j["diagnostics"]["fit"]["references"]["count"], 12);
  EXPECT_EQ(j["diagnostics"]["fit"]["references"]["automatic"], true);
  for (const char* s : {"segment", "thin_plate", "fit", "prepare", "reconstruct", "total"})
    EXPECT_GE(j["seconds"][s].get<double>(), 0.0) << s;
  EXPECT_EQ(j["outputs"].size(), 3u);
  for (const auto& o : j["outputs"]) EXPECT_EQ(o["sha256"].get<std::string>().size(), 64u);
  // A bad method name is an invalid option (before any work), a stage error
  // names its stage.
  EXPECT_NE(std::system((exe.string() + " -q transfer --patch x --base y --out z --method nope"
                         " >/dev/null 2>&1").c_str()), 0);
  const std::string bad = exe.string() + " -q transfer --patch " + (dir / "patch.ply").string() +
                          " --base " + (dir / "base.ply").string() + " --threshold 0.999 --out " +
                          (dir / "o2.ply").string() + " > " + (dir / "err.txt").string() + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 3);
  std::ifstream err(dir / "err.txt");
  const std::string text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("segment: "), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir / "o2.ply"));
}

