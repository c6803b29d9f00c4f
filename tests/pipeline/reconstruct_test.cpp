// libblend/pipeline/reconstruct.h: the reconstruction stage — method registry,
// contract (p′ = 𝒫′ on I_smooth), boundary blending, errors — and the
// example plugin from experiments/.
#include "libblend/pipeline/reconstruct.h"

#include <gtest/gtest.h>

#include <cmath>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/segment.h"
#include "libblend/synth/synth.h"
#include "libblend/pipeline/thinplate.h"
#include "tests/test_support.h"

// The example plugin, registered exactly as the blend program does it.
#include "examples/laplacian_coords_method.h"

using namespace blend;

namespace {
[[maybe_unused]] const bool kExamplesRegistered =
    (blend::examples::register_laplacian_coords_method(), true);
}  // namespace

namespace {

struct Case {
  Mesh patch;
  ThinPlateResult tp;
  SegmentResult seg;
  MatX3 fitted;
};

// Bump patch (features inside or touching the boundary), segmented, its
// thin-plate, and a fitted thin-plate = the thin-plate bent onto a cylinder
// of radius R about the y axis (isometric in x).
Case setup(std::uint64_t seed, double R, int resolution = 33) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.seed = seed;
  o.count = 2;
  o.amplitude = 0.06;
  o.sigma = 0.05;
  Case s;
  s.patch = synth::bump_patch(o).mesh;
  s.seg = segment(s.patch);
  s.tp = thin_plate(s.patch, s.seg);
  const auto T = points(s.tp.mesh);
  s.fitted.resize(T.rows(), 3);
  for (Eigen::Index i = 0; i < T.rows(); ++i) {
    const double u = T(i, 0), z = T(i, 2);
    s.fitted.row(i) << (R + z) * std::sin(u / R), T(i, 1), (R + z) * std::cos(u / R) - R;
  }
  return s;
}

}  // namespace

TEST(Reconstruct, BuiltInsAndThePluginAreRegistered) {
  const auto names = reconstruction_method_names();
  for (const char* m : {"arap", "biharmonic", "lattice", "laplacian-coords"})
    EXPECT_NE(std::find(names.begin(), names.end(), m), names.end()) << m;
  EXPECT_FALSE(reconstruction_method_description("laplacian-coords").empty());
  EXPECT_EQ(make_reconstruction_method("laplacian-coords")->name(), "laplacian-coords");
  try {
    make_reconstruction_method("nope");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("arap, biharmonic"), std::string::npos) << e.what();
  }
  EXPECT_THROW(register_reconstruction_method("", [] { return nullptr; }), InvalidInput);
}

TEST(Reconstruct, SmoothVerticesLandExactlyOnTheFittedThinPlateForEveryMethod) {
  const Case s = setup(2, 1.0);
  for (const auto& m : reconstruction_method_names()) {
    ReconstructOptions o;
    o.method = m;
    const auto r = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o, &s.seg.components);
    ASSERT_EQ(r.positions.rows(), s.fitted.rows()) << m;
    for (int i : s.seg.smooth) ASSERT_EQ(r.positions.row(i), s.fitted.row(i)) << m << " vertex " << i;
    EXPECT_TRUE(r.positions.allFinite()) << m;
    EXPECT_EQ(r.flipped_smooth_faces, 0) << m;
    EXPECT_GT(r.max_detail, 0.01) << m;  // the features are still there
    EXPECT_EQ(r.method, m);
  }
}

TEST(Reconstruct, PluginReproducesATranslationAndTakesItsParameter) {
  const Case s = setup(2, 1.0);
  const Eigen::RowVector3d t(0.5, -0.25, 2.0);
  const MatX3 moved = MatX3(points(s.tp.mesh)).rowwise() + t;
  ReconstructOptions o;
  o.method = "laplacian-coords";
  auto r = reconstruct(s.patch, s.tp.mesh, moved, s.seg.smooth, o);
  const MatX3 expect = MatX3(points(s.patch)).rowwise() + t;
  EXPECT_LT((r.positions - expect).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_EQ(r.metrics.at("detail_scale"), 1.0);
  // detail_scale = 0: the features are flattened onto the (moved) thin-plate
  // up to the Laplace fill: much less detail than before.
  o.parameters["detail_scale"] = 0.0;
  const auto flat = reconstruct(s.patch, s.tp.mesh, moved, s.seg.smooth, o);
  EXPECT_LT(flat.max_detail, 0.2 * r.max_detail);
}

TEST(Reconstruct, PreparedMethodGivesTheSameResultAndIsCheckedAgainstTheOptions) {
  const Case s = setup(2, 0.8);
  for (const char* m : {"arap", "biharmonic", "laplacian-coords"}) {
    ReconstructOptions o;
    o.method = m;
    const auto fresh = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o);
    auto prepared = prepare_reconstruction(s.patch, s.tp.mesh, s.seg.smooth, o);
    ASSERT_EQ(prepared->name(), m);
    const auto r = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o, nullptr, MatX2(),
                               prepared.get());
    EXPECT_EQ(r.positions, fresh.positions) << m;  // bit for bit
    EXPECT_EQ(r.iterations, fresh.iterations) << m;
    // Reused for new targets: still the fresh answer for those.
    const MatX3 moved = s.fitted.array() + 0.25;
    EXPECT_EQ(reconstruct(s.patch, s.tp.mesh, moved, s.seg.smooth, o, nullptr, MatX2(),
                          prepared.get()).positions,
              reconstruct(s.patch, s.tp.mesh, moved, s.seg.smooth, o).positions) << m;
  }
  // Prepared for another smooth set: recomputed, not silently reused.
  ReconstructOptions o;
  std::vector<int> fewer(s.seg.smooth.begin() + 5, s.seg.smooth.end());
  auto other = prepare_reconstruction(s.patch, s.tp.mesh, fewer, o);
  EXPECT_EQ(reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o, nullptr, MatX2(),
                        other.get()).positions,
            reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o).positions);
  // Prepared with other ARAP options: iteration options (Anderson,
  // tolerance) are taken over, a different energy refactors; either way the
  // result is the fresh one for the options given.
  auto prepared = prepare_reconstruction(s.patch, s.tp.mesh, s.seg.smooth, o);
  for (int variant = 0; variant < 2; ++variant) {
    ReconstructOptions changed;
    if (variant == 0) {
      changed.arap.anderson = 0;
      changed.arap.tolerance = 1e-8;
    } else {
      changed.arap.energy = solvers::ArapEnergy::Spokes;
    }
    const auto fresh = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, changed);
    const auto reused = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, changed, nullptr,
                                    MatX2(), prepared.get());
    EXPECT_EQ(reused.positions, fresh.positions) << variant;
    EXPECT_EQ(reused.iterations, fresh.iterations) << variant;
    const auto defaults = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o);
    EXPECT_GT((reused.positions - defaults.positions).cwiseAbs().maxCoeff(), 0.0)
        << variant << ": the options made a difference";
  }
  // A prepared method other than the options' is refused.
  ReconstructOptions bh;
  bh.method = "biharmonic";
  EXPECT_THROW(reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, bh, nullptr, MatX2(),
                           other.get()),
               InvalidInput);
  EXPECT_THROW(prepare_reconstruction(s.patch, s.tp.mesh, {}, o), InvalidInput);
}

TEST(Reconstruct, ArapInitialGuessesAgree) {
  const Case s = setup(2, 0.6);
  std::vector<MatX3> results;
  for (auto g : {ArapInitialGuess::Biharmonic, ArapInitialGuess::Fitted, ArapInitialGuess::Rest,
                 ArapInitialGuess::Detail}) {
    ReconstructOptions o;
    o.arap_initial_guess = g;
    o.arap.tolerance = 1e-10;
    o.arap.max_iterations = 2000;
    results.push_back(reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o).positions);
  }
  // Same minimum from every start (the problem is well constrained).
  EXPECT_LT((results[0] - results[1]).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((results[0] - results[2]).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((results[0] - results[3]).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(Reconstruct, BoundaryBlendingFadesOnlyComponentsTouchingTheBoundary) {
  // A seed whose segmentation has a component touching the boundary and one
  // that does not.
  Case s;
  bool found = false;
  for (std::uint64_t seed = 1; seed < 200 && !found; ++seed) {
    synth::BumpOptions o;
    o.patch.resolution = 33;
    o.patch.seed = seed;
    o.count = 2;
    o.amplitude = 0.06;
    o.sigma = 0.05;
    Mesh patch = synth::bump_patch(o).mesh;
    SegmentResult seg = segment(patch);
    int touching = 0;
    for (const auto& c : seg.components) touching += c.touches_boundary ? 1 : 0;
    if (touching == 1 && seg.components.size() == 2) {
      s.patch = patch;
      s.seg = seg;
      found = true;
    }
  }
  ASSERT_TRUE(found) << "no seed with one boundary-touching bump";
  s.tp = thin_plate(s.patch, s.seg);
  s.fitted = points(s.tp.mesh);  // identity fit: P′ = P before blending
  int touching = s.seg.components[0].touches_boundary ? 0 : 1, inner = 1 - touching;

  ReconstructOptions o;
  o.method = "biharmonic";
  o.blend = BoundaryBlend::Off;
  const auto off = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o, &s.seg.components);
  EXPECT_FALSE(off.blend.applied);
  EXPECT_LT((off.positions - MatX3(points(s.patch))).cwiseAbs().maxCoeff(), 1e-9);

  o.blend = BoundaryBlend::Auto;
  o.blend_width = 0.15;
  const auto au = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o, &s.seg.components);
  ASSERT_TRUE(au.blend.applied);
  EXPECT_EQ(au.blend.reason, "features touch the boundary");
  ASSERT_EQ(au.blend.faded_components, std::vector<int>{touching});
  EXPECT_GT(au.blend.band_vertices, 0);
  EXPECT_GT(au.blend.max_removed, 0.0);
  // The inner component is untouched, the touching one lost detail near
  // the boundary (and only there).
  const auto P = points(s.patch);
  for (int v : s.seg.components[static_cast<size_t>(inner)].vertices)
    EXPECT_LT((au.positions.row(v) - P.row(v)).norm(), 1e-9);
  double removed = 0.0;
  for (int v : s.seg.components[static_cast<size_t>(touching)].vertices)
    removed = std::max(removed, (au.positions.row(v) - P.row(v)).norm());
  EXPECT_GT(removed, 1e-4);

  // Without a segmentation Auto does nothing; On fades regardless.
  const auto none = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o, nullptr);
  EXPECT_FALSE(none.blend.applied);
  o.blend = BoundaryBlend::On;
  const auto on = reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o, &s.seg.components);
  EXPECT_TRUE(on.blend.applied);
  EXPECT_EQ(on.blend.reason, "requested");
  EXPECT_GE(on.blend.band_vertices, au.blend.band_vertices);
}

TEST(Reconstruct, ErrorsAreRefusedWithTheStageName) {
  const Case s = setup(2, 1.0, 17);
  auto expect_error = [&](auto&& fn, const std::string& what) {
    try {
      fn();
      ADD_FAILURE() << "expected InvalidInput: " << what;
    } catch (const InvalidInput& e) {
      EXPECT_EQ(std::string(e.what()).rfind("reconstruct: ", 0), 0u) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error([&] { reconstruct(s.patch, s.tp.mesh, MatX3::Zero(3, 3), s.seg.smooth); }, "rows");
  expect_error([&] { reconstruct(s.patch, s.tp.mesh, s.fitted, {}); }, "empty");
  expect_error([&] { reconstruct(s.patch, s.tp.mesh, s.fitted, {0, 0}); }, "repeats");
  expect_error([&] { reconstruct(s.patch, s.tp.mesh, s.fitted, {100000}); }, "out of range");
  MatX3 nan = s.fitted;
  nan(0, 0) = std::nan("");
  expect_error([&] { reconstruct(s.patch, s.tp.mesh, nan, s.seg.smooth); }, "non-finite");
  ReconstructOptions o;
  o.method = "nope";
  expect_error([&] { reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o); }, "unknown");
  o.method = "arap";
  o.blend_width = 0.0;
  expect_error([&] { reconstruct(s.patch, s.tp.mesh, s.fitted, s.seg.smooth, o); }, "blend_width");
}

TEST(Reconstruct, CountFlippedFaces) {
  const Mesh g = test::grid(2, 2);
  const MatX3 X = points(g);
  const MatX3i F = faces(g);
  EXPECT_EQ(count_flipped_faces(X, X, F), 0);
  MatX3 mirrored = X;
  mirrored.col(0) *= -1.0;
  EXPECT_EQ(count_flipped_faces(mirrored, X, F), static_cast<int>(F.rows()));
  MatX3 collapsed = X;
  collapsed.row(4) = X.row(0);  // the centre vertex onto a corner
  EXPECT_GT(count_flipped_faces(collapsed, X, F), 0);
  std::vector<std::uint8_t> none(X.rows(), 0);
  EXPECT_EQ(count_flipped_faces(mirrored, X, F, &none), 0);
}
