// libblend/pipeline/lattice.h: the coarse skinning lattice, and how it compares with
// plain ARAP on a deliberately bad mesh.
#include "libblend/pipeline/lattice.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <random>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/reconstruct.h"
#include "libblend/synth/synth.h"
#include "solvers/deform/arap.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

// A flat bump patch with its analytic thin-plate (the support, z = 0), the
// ground-truth smooth set, and the truth of an isometric wrap onto a
// cylinder of radius R (axis along y through (0, 0, −R)): 𝒫′ = S(u, v) and
// P_truth = S + h n.
struct Wrapped {
  Mesh patch, thin_plate;
  MatX2 uv;
  std::vector<int> smooth;
  MatX3 fitted, truth;
  std::vector<synth::Feature> features;
};

Eigen::RowVector3d wrap(double u, double v, double h, double R) {
  return {(R + h) * std::sin(u / R), v, (R + h) * std::cos(u / R) - R};
}

// `bad`: the (u, v) of the mesh are perturbed into slivers and a
// near-degenerate cluster, heights are re-evaluated analytically there, so
// the surface is the same and only the triangulation is bad.
Wrapped wrapped_bumps(int resolution, double R, bool bad) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.size = 1.0;
  o.count = 3;
  o.amplitude = 0.06;
  o.sigma = 0.04;
  o.patch.seed = 3;
  synth::Patch p = synth::bump_patch(o);
  Wrapped w;
  w.features = p.features;
  const double h = 1.0 / (resolution - 1);
  MatX2 uv = p.uv;
  if (bad) {
    std::mt19937_64 rng(7);
    for (Eigen::Index i = 0; i < uv.rows(); ++i) {
      const int gi = static_cast<int>(i % resolution), gj = static_cast<int>(i / resolution);
      if (gi == 0 || gj == 0 || gi == resolution - 1 || gj == resolution - 1) continue;
      // Slivers: every other column pushed 0.45 h towards its right
      // neighbour (triangles with a 10:1 aspect ratio), everywhere.
      if (gi % 2 == 1) uv(i, 0) += 0.45 * h;
    }
    // A near-degenerate region: the vertices within 2.5 h of each bump's
    // centre shrunk towards it by a factor 1e-3 (tiny triangles surrounded by
    // a ring of needles), right where the features are.
    for (const auto& f : p.features)
      for (Eigen::Index i = 0; i < uv.rows(); ++i) {
        const Eigen::Vector2d d = uv.row(i).transpose() - f.center;
        if (d.norm() < 2.5 * h) uv.row(i) = (f.center + 1e-3 * d).transpose();
      }
  }
  const auto n = uv.rows();
  MatX3 P(n, 3), S(n, 3), T(n, 3);
  std::vector<double> height(static_cast<size_t>(n), 0.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    double z = 0.0;
    for (const auto& f : p.features) z += synth::feature_height(f, uv.row(i).transpose());
    // Compact bumps: below the mask threshold the height is exactly 0.
    if (std::abs(z) <= o.patch.mask_fraction * o.amplitude) z = 0.0;
    height[static_cast<size_t>(i)] = z;
    P.row(i) << uv(i, 0), uv(i, 1), z;
    S.row(i) << uv(i, 0), uv(i, 1), 0.0;
    T.row(i) = wrap(uv(i, 0), uv(i, 1), z, R);
  }
  const MatX3i F = faces(p.mesh);
  w.patch = make_mesh(P, F);
  w.thin_plate = make_mesh(S, F);
  w.uv = uv;
  w.truth = T;
  w.fitted.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) w.fitted.row(i) = wrap(uv(i, 0), uv(i, 1), 0.0, R);
  // Smooth: height 0 and no neighbour with height (one ring of margin).
  for (auto v : w.patch.vertices()) {
    bool s = height[static_cast<size_t>(v.idx())] == 0.0;
    for (auto u : w.patch.vv_range(v)) s = s && height[static_cast<size_t>(u.idx())] == 0.0;
    if (s) w.smooth.push_back(v.idx());
  }
  return w;
}

struct Score {
  int flipped = 0;        ///< faces whose normal opposes the truth's
  double rms = 0.0;       ///< RMS distance to the truth, feature vertices
  double max_err = 0.0;   ///< max distance to the truth
  int iterations = 0;
  bool converged = false;
  double seconds = 0.0;
};

Score score(const Wrapped& w, const MatX3& X) {
  Score s;
  const MatX3i F = faces(w.patch);
  s.flipped = count_flipped_faces(X, w.truth, F);
  std::vector<std::uint8_t> smooth(w.patch.n_vertices(), 0);
  for (int i : w.smooth) smooth[static_cast<size_t>(i)] = 1;
  double sum = 0.0;
  int cnt = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const double e = (X.row(i) - w.truth.row(i)).norm();
    s.max_err = std::max(s.max_err, e);
    if (!smooth[static_cast<size_t>(i)]) sum += e * e, ++cnt;
  }
  s.rms = cnt ? std::sqrt(sum / cnt) : 0.0;
  return s;
}

ReconstructResult run(const Wrapped& w, const std::string& method, int max_iterations = 200) {
  ReconstructOptions o;
  o.method = method;
  o.arap.max_iterations = max_iterations;
  o.blend = BoundaryBlend::Off;
  return reconstruct(w.patch, w.thin_plate, w.fitted, w.smooth, o, nullptr, w.uv);
}

}  // namespace

TEST(Lattice, IsASubsetOfTheThinPlateAndReproducesTheRestPose) {
  const Wrapped w = wrapped_bumps(33, 1.0, false);
  LatticeOptions o;
  o.ratio = 0.1;
  const Lattice L = build_lattice(w.patch, w.thin_plate, w.uv, o);
  const auto n = static_cast<int>(w.patch.n_vertices());
  // Boundary locked (4·32 vertices) + 10% of the interior.
  EXPECT_GE(static_cast<int>(L.coarse.n_vertices()), 128 + 96);
  EXPECT_LE(static_cast<int>(L.coarse.n_vertices()), 128 + 120);
  const auto C = points(L.coarse), Tp = points(w.thin_plate);
  for (size_t j = 0; j < L.fine_vertex.size(); ++j) {
    ASSERT_GE(L.fine_vertex[j], 0);
    ASSERT_LT(L.fine_vertex[j], n);
    EXPECT_EQ(C.row(static_cast<Eigen::Index>(j)), Tp.row(L.fine_vertex[j]));
  }
  EXPECT_EQ(L.snapped_outside, 0);
  // Rest pose: the lattice left undeformed reproduces P (exactly, up to
  // rounding), whatever the smooth set.
  const LatticeResult r = deform_lattice(L, w.patch, points(w.thin_plate), w.smooth, o);
  EXPECT_LT((r.positions - MatX3(points(w.patch))).cwiseAbs().maxCoeff(), 1e-14);
  // Valid barycentric weights.
  EXPECT_GE(L.bary.minCoeff(), 0.0);
  EXPECT_LT((L.bary.rowwise().sum().array() - 1.0).abs().maxCoeff(), 1e-12);
}

TEST(Lattice, RigidMotionOfTheConstraintsIsReproduced) {
  const Wrapped w = wrapped_bumps(33, 1.0, false);
  const Eigen::Matrix3d Rm = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::RowVector3d t(0.3, -1.0, 2.0);
  const MatX3 moved = (MatX3(points(w.thin_plate)) * Rm.transpose()).rowwise() + t;
  const Lattice L = build_lattice(w.patch, w.thin_plate, w.uv);
  const LatticeResult r = deform_lattice(L, w.patch, moved, w.smooth);
  const MatX3 expect = (MatX3(points(w.patch)) * Rm.transpose()).rowwise() + t;
  EXPECT_LT((r.positions - expect).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT(r.max_snap, 1e-10);
}

TEST(Lattice, InvalidInputIsRefused) {
  const Wrapped w = wrapped_bumps(17, 1.0, false);
  EXPECT_THROW(build_lattice(w.patch, w.thin_plate, w.uv, {.ratio = 0.0}), InvalidInput);
  EXPECT_THROW(build_lattice(w.patch, w.thin_plate, MatX2::Zero(3, 2)), InvalidInput);
  const Lattice L = build_lattice(w.patch, w.thin_plate, w.uv);
  EXPECT_THROW(deform_lattice(L, w.patch, MatX3::Zero(3, 3), w.smooth), InvalidInput);
  EXPECT_THROW(deform_lattice(L, w.patch, w.fitted, {-1}), InvalidInput);
}

// The comparison the issue asks for: a bump patch whose triangulation is
// made bad (every other column pushed into 10:1 slivers; the vertices around
// each bump centre shrunk 1000× into a near-degenerate cluster ringed by
// needles), wrapped onto a cylinder with a known truth. Measured: flipped
// triangles against the truth, iterations, convergence, error. Plain ARAP
// (spokes and rims, clamped cotangents) is compared with the lattice.
TEST(Lattice, BadMeshArapVersusLattice) {
  const double R = 0.5;
  std::map<std::string, Score> scores;
  for (bool bad : {false, true}) {
    const Wrapped w = wrapped_bumps(49, R, bad);
    for (const std::string m : {"arap", "lattice", "biharmonic"}) {
      ReconstructResult r;
      try {
        r = run(w, m, 500);
      } catch (const std::exception& e) {
        std::printf("%s mesh, %s: threw %s\n", bad ? "bad " : "good", m.c_str(), e.what());
        ADD_FAILURE() << m << " threw: " << e.what();
        continue;
      }
      Score s = score(w, r.positions);
      s.iterations = r.iterations;
      s.converged = r.converged;
      s.seconds = r.seconds_total;
      scores[(bad ? "bad/" : "good/") + m] = s;
      std::printf("%s mesh, %-10s: flipped %4d of %zu faces, RMS err %.5f, max err %.5f, %3d it "
                  "(%s), %.3f s\n",
                  bad ? "bad " : "good", m.c_str(), s.flipped, static_cast<size_t>(w.patch.n_faces()),
                  s.rms, s.max_err, s.iterations, s.converged ? "converged" : "NOT converged",
                  s.seconds);
      RecordProperty((bad ? "bad_" : "good_") + m + "_flipped", s.flipped);
      RecordProperty((bad ? "bad_" : "good_") + m + "_iterations", s.iterations);
      RecordProperty((bad ? "bad_" : "good_") + m + "_rms", std::to_string(s.rms));
    }
  }
  // Good mesh: nobody flips anything.
  EXPECT_EQ(scores["good/arap"].flipped, 0);
  EXPECT_EQ(scores["good/lattice"].flipped, 0);
  // Bad mesh: the lattice flips nothing and stays close to the truth.
  EXPECT_EQ(scores["bad/lattice"].flipped, 0);
  EXPECT_LT(scores["bad/lattice"].rms, 0.01);
  EXPECT_TRUE(scores["bad/lattice"].converged);
  // Measured: ARAP copes with this mesh too (spokes-and-rims energy,
  // cotangents clamped at 1e4, the tails held at the transported detail): no
  // flip, converged, and closer to the truth than the lattice. Asserted so
  // that a regression (or a better bad mesh) shows up here.
  EXPECT_EQ(scores["bad/arap"].flipped, 0);
  EXPECT_TRUE(scores["bad/arap"].converged);
  EXPECT_LT(scores["bad/arap"].rms, 0.5 * scores["bad/lattice"].rms);
}
