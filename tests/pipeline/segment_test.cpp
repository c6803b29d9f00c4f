// Segmentation (paper §3.1, libblend/pipeline/segment.h): accuracy against the
// synthetic generators' ground truth, and every edge case of the stage.
#include "libblend/pipeline/segment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "libblend/core/errors.h"
#include "libblend/synth/synth.h"
#include "libblend/core/topology.h"
#include "tests/test_support.h"

namespace blend {
namespace {

double iou(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  int inter = 0, uni = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    inter += a[i] && b[i];
    uni += a[i] || b[i];
  }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / uni;
}

// The whole feature at the default split: the ground-truth mask is taken at
// the level down to which the default split follows a feature's tail.
const double kWholeMask = SegmentOptions{}.capture_fraction;
// The level of the paper's and the height split's masks.
constexpr double kCoreMask = 0.02;

synth::PatchOptions patch_options(int resolution, double mask_fraction = kWholeMask) {
  synth::PatchOptions p;
  p.resolution = resolution;
  p.mask_fraction = mask_fraction;
  return p;
}

synth::Patch make_patch(synth::FeatureKind kind, int resolution, double mask_fraction = kWholeMask) {
  switch (kind) {
    case synth::FeatureKind::bump: {
      synth::BumpOptions o;
      o.patch = patch_options(resolution, mask_fraction);
      return synth::bump_patch(o);
    }
    case synth::FeatureKind::scratch: {
      synth::ScratchOptions o;
      o.patch = patch_options(resolution, mask_fraction);
      return synth::scratch_patch(o);
    }
    case synth::FeatureKind::cage: {
      synth::CageOptions o;
      o.patch = patch_options(resolution, mask_fraction);
      return synth::cage_patch(o);
    }
    case synth::FeatureKind::noise: {
      synth::NoiseOptions o;
      o.patch = patch_options(resolution, mask_fraction);
      return synth::noise_patch(o);
    }
  }
  return {};
}

const char* kind_name(synth::FeatureKind k) {
  switch (k) {
    case synth::FeatureKind::bump: return "bump";
    case synth::FeatureKind::scratch: return "scratch";
    case synth::FeatureKind::cage: return "cage";
    case synth::FeatureKind::noise: return "noise";
  }
  return "?";
}

/// Concatenation of two meshes (disjoint components).
Mesh concatenate(const Mesh& a, const Mesh& b, const Eigen::RowVector3d& shift) {
  const MatX3i Fa = faces(a), Fb = faces(b);
  MatX3 V(a.n_vertices() + b.n_vertices(), 3);
  V.topRows(a.n_vertices()) = points(a);
  V.bottomRows(b.n_vertices()) = points(b).rowwise() + shift;
  MatX3i F(Fa.rows() + Fb.rows(), 3);
  F.topRows(Fa.rows()) = Fa;
  F.bottomRows(Fb.rows()) = Fb.array() + static_cast<int>(a.n_vertices());
  return make_mesh(V, F);
}

struct Accuracy {
  synth::FeatureKind kind;
  int resolution;
  double min_iou;
};

class SegmentAccuracy : public ::testing::TestWithParam<Accuracy> {};

// IoU with the generator's ground-truth mask at the default options, flat
// support: the bar of 0.9 for bumps, cages and scratches. The
// scratch (σ = width/4, half a grid spacing at 65) reached only 0.81 / 0.84
// with the score alone; the height refinement against the thin-plate brings
// its faded ends and flanks in line with the mask (docs/segmentation.md).
// Noise: the paper itself says separation is poor; its bound is a
// regression guard.
TEST_P(SegmentAccuracy, IoUWithGroundTruth) {
  const auto& a = GetParam();
  const auto p = make_patch(a.kind, a.resolution);
  const auto r = segment(p.mesh);
  const double v = iou(r.is_feature, p.feature_mask);
  std::printf("[ IoU ] %-7s resolution %3d: %.3f (%zu detected, %d truth)\n", kind_name(a.kind),
              a.resolution, v, r.feature.size(),
              static_cast<int>(std::count(p.feature_mask.begin(), p.feature_mask.end(), 1)));
  EXPECT_GE(v, a.min_iou);
}

INSTANTIATE_TEST_SUITE_P(
    Kinds, SegmentAccuracy,
    ::testing::Values(Accuracy{synth::FeatureKind::bump, 65, 0.9},
                      Accuracy{synth::FeatureKind::bump, 129, 0.9},
                      Accuracy{synth::FeatureKind::cage, 65, 0.9},
                      Accuracy{synth::FeatureKind::cage, 129, 0.9},
                      Accuracy{synth::FeatureKind::scratch, 65, 0.9},
                      Accuracy{synth::FeatureKind::scratch, 129, 0.9},
                      Accuracy{synth::FeatureKind::noise, 65, 0.88},
                      Accuracy{synth::FeatureKind::noise, 129, 0.88}),
    [](const auto& info) {
      return std::string(kind_name(info.param.kind)) + "_" + std::to_string(info.param.resolution);
    });

TEST(SegmentRefinement, ScratchOnCurvedSupports) {
  // The plate follows a cylinder support (radius 2), so the height stays the
  // detail height there too. (Sphere support: 0.72, docs/segmentation.md.)
  for (auto support : {synth::SupportKind::cylinder}) {
    synth::ScratchOptions o;
    o.patch = patch_options(65);
    o.patch.support = support;
    const auto p = synth::scratch_patch(o);
    const auto r = segment(p.mesh);
    EXPECT_TRUE(r.diagnostics.refined);
    EXPECT_GE(iou(r.is_feature, p.feature_mask), 0.9);
  }
}

TEST(SegmentRefinement, WholeSplitKeepsAWideFeaturesFillAcrossPasses) {
  // A bump's region is grown by half its width: the passes' additions stay
  // inside it, so fewer fills are factored than passes run.
  const auto bump = make_patch(synth::FeatureKind::bump, 129);
  const auto wide = segment(bump.mesh);
  ASSERT_TRUE(wide.diagnostics.refined);
  EXPECT_GE(wide.diagnostics.capture_passes, 2);
  EXPECT_LT(wide.diagnostics.refine_factorizations, 1 + wide.diagnostics.capture_passes);
  // A scratch's region is refine_rings wide: a pass that grows the set
  // towards the rim gets a new fill.
  synth::ScratchOptions o;
  o.patch = patch_options(65);
  o.patch.support = synth::SupportKind::cylinder;
  const auto narrow = segment(synth::scratch_patch(o).mesh);
  ASSERT_TRUE(narrow.diagnostics.refined);
  EXPECT_GE(narrow.diagnostics.refine_factorizations, 2);
  // The height split solves one fill.
  SegmentOptions h;
  h.split = SplitMethod::height;
  EXPECT_EQ(segment(bump.mesh, h).diagnostics.refine_factorizations, 1);
}

TEST(SegmentRefinement, HeightIsTheDetailHeightOnAFlatSupport) {
  // Flat support: the plate of the grown region is the plane z = 0 up to the
  // Gaussian tail left outside it, so the refinement's height is |h|.
  const auto p = make_patch(synth::FeatureKind::bump, 65);
  const auto r = segment(p.mesh);
  ASSERT_TRUE(r.diagnostics.refined);
  ASSERT_EQ(r.height.size(), p.mesh.n_vertices());
  const double A = 0.05;  // BumpOptions::amplitude
  double worst = 0.0;
  for (std::size_t i = 0; i < r.height.size(); ++i)
    if (r.height[i] > 0.0) worst = std::max(worst, std::abs(r.height[i] - std::abs(p.height[i])));
  EXPECT_LT(worst, 0.01 * A);
  EXPECT_GT(r.diagnostics.refine_region, static_cast<int>(r.feature.size()));
  EXPECT_LT(r.diagnostics.refine_solve_residual, 1e-8);
}

TEST(SegmentRefinement, OffKeepsTheScoreSetAndTheOldScratchAccuracy) {
  const auto p = make_patch(synth::FeatureKind::scratch, 129, kCoreMask);
  SegmentOptions o, h;
  o.split = SplitMethod::paper;
  h.split = SplitMethod::height;
  const auto off = segment(p.mesh, o);
  const auto on = segment(p.mesh, h);
  EXPECT_FALSE(off.diagnostics.refined);
  for (double h : off.height) EXPECT_EQ(h, 0.0);
  EXPECT_EQ(off.score, on.score);  // the score is unchanged, only the set
  // The score alone misses the faded ends and takes a ring of flank.
  EXPECT_LT(iou(off.is_feature, p.feature_mask), 0.88);
  EXPECT_GT(iou(on.is_feature, p.feature_mask), iou(off.is_feature, p.feature_mask) + 0.05);
  EXPECT_GT(on.diagnostics.refine_added, 0);
  EXPECT_GT(on.diagnostics.refine_removed, 0);
}

TEST(SegmentRefinement, WallFeetKeepTheCageBorder) {
  // The grid vertices at the foot of a cage's vertical wall stand 0 off the
  // plate (height 0 in the ground truth) but belong to the footprint; the
  // wall rule brings them in.
  const auto p = make_patch(synth::FeatureKind::cage, 65);
  const auto r = segment(p.mesh);
  EXPECT_GT(r.diagnostics.refine_wall_feet, 0);
  int feet = 0, found = 0;
  for (std::size_t i = 0; i < p.height.size(); ++i)
    if (p.feature_mask[i] && p.height[i] == 0.0) {
      ++feet;
      found += r.is_feature[i];
    }
  ASSERT_GT(feet, 0);
  EXPECT_EQ(found, feet);
}

TEST(Segment, ScoresAreFiniteInUnitIntervalAndDeterministic) {
  const auto p = make_patch(synth::FeatureKind::bump, 65);
  const auto a = segment(p.mesh), b = segment(p.mesh);
  ASSERT_EQ(a.score.size(), p.mesh.n_vertices());
  for (double s : a.score) {
    ASSERT_TRUE(std::isfinite(s));
    ASSERT_GE(s, 0.0);
    ASSERT_LE(s, 1.0);
  }
  EXPECT_EQ(a.score, b.score);
  EXPECT_EQ(a.feature, b.feature);
  EXPECT_EQ(a.feature.size() + a.smooth.size(), p.mesh.n_vertices());
  EXPECT_EQ(a.diagnostics.mesh_components, 1);
  EXPECT_EQ(a.diagnostics.boundary_loops, 1);
  EXPECT_TRUE(a.warnings.empty());
  EXPECT_LT(a.diagnostics.smoothing_solve.relative_residual, 1e-8);
  // One component per bump.
  EXPECT_EQ(a.components.size(), p.features.size());
}

TEST(Segment, BackendsAgree) {
  const auto p = make_patch(synth::FeatureKind::cage, 65);
  SegmentOptions o;
  ASSERT_EQ(o.solver, "cg-jacobi");
  const auto a = segment(p.mesh, o);
  for (const char* name : {"ldlt", "cholmod", "cg"}) {
    o.solver = name;
    const auto b = segment(p.mesh, o);
    EXPECT_EQ(a.feature, b.feature) << name;
    double d = 0.0, s = 0.0;
    for (std::size_t i = 0; i < a.score.size(); ++i) d = std::max(d, std::abs(a.score[i] - b.score[i]));
    for (Eigen::Index i = 0; i < a.smoothed.rows(); ++i)
      s = std::max(s, (a.smoothed.row(i) - b.smoothed.row(i)).norm());
    EXPECT_LT(d, 1e-8) << name;
    EXPECT_LT(s, 1e-9 * a.diagnostics.mean_edge_length) << name;
  }
}

TEST(Segment, NonConvergedJacobiCgFallsBackToCholmodWithAWarning) {
  const auto p = make_patch(synth::FeatureKind::bump, 33);
  SegmentOptions o;
  o.smoothing_max_iterations = 1;  // far too few
  const auto r = segment(p.mesh, o);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("solved with cholmod"), std::string::npos) << r.warnings[0];
  EXPECT_TRUE(r.diagnostics.smoothing_solve.converged);
  SegmentOptions c;
  c.solver = "cholmod";
  EXPECT_EQ(r.feature, segment(p.mesh, c).feature);
  // Another iterative backend that does not converge is an error.
  o.solver = "cg";
  EXPECT_THROW(segment(p.mesh, o), SolverError);
}

TEST(Segment, SmoothingStepIsWellConditionedForJacobiCg) {
  // M − tL with t = λh̄² is a small perturbation of the mass matrix: the
  // default Jacobi-preconditioned CG needs a handful of iterations, at
  // every resolution (so the stage needs no factorization).
  for (int res : {33, 129}) {
    const auto p = make_patch(synth::FeatureKind::bump, res);
    const auto r = segment(p.mesh);
    EXPECT_TRUE(r.diagnostics.smoothing_solve.converged);
    EXPECT_LE(r.diagnostics.smoothing_solve.iterations, 40) << res;
    EXPECT_LT(r.diagnostics.smoothing_solve.relative_residual, 1e-9) << res;
  }
}

TEST(Segment, BoundaryVerticesAreSmoothAndFixedInSmoothing) {
  const auto p = make_patch(synth::FeatureKind::bump, 33);
  const auto r = segment(p.mesh);
  for (const auto& loop : boundary_loops(p.mesh))
    for (int v : loop) {
      EXPECT_FALSE(r.is_feature[static_cast<std::size_t>(v)]);
      EXPECT_EQ(r.displacement[static_cast<std::size_t>(v)], 0.0);
    }
}

TEST(Segment, FillHolesCompletesTheCagePlateau) {
  // The flat top of an extruded cube scores 0; without filling, only its
  // rim is a feature.
  const auto p = make_patch(synth::FeatureKind::cage, 65);
  SegmentOptions o;
  const auto filled = segment(p.mesh, o);
  o.fill_holes = false;
  const auto open = segment(p.mesh, o);
  EXPECT_GT(filled.diagnostics.added_fill, 0);
  EXPECT_EQ(open.diagnostics.added_fill, 0);
  EXPECT_GT(iou(filled.is_feature, p.feature_mask), iou(open.is_feature, p.feature_mask) + 0.1);
}

TEST(Segment, CleanupKnobs) {
  const auto p = make_patch(synth::FeatureKind::bump, 65);
  SegmentOptions o;
  const auto base = segment(p.mesh, o);
  o.dilate = 2;
  const auto grown = segment(p.mesh, o);
  EXPECT_GT(grown.feature.size(), base.feature.size());
  EXPECT_GT(grown.diagnostics.added_dilation, 0);
  for (int v : base.feature) EXPECT_TRUE(grown.is_feature[static_cast<std::size_t>(v)]);
  // Erosion acts on the score set (the refinement then redraws the edge).
  o = {};
  o.split = SplitMethod::paper;
  const auto narrow = segment(p.mesh, o);
  o.erode = 0;
  const auto wide = segment(p.mesh, o);
  EXPECT_GT(wide.feature.size(), narrow.feature.size());
  o = {};
  o.min_component_size = 100000;  // larger than any bump
  EXPECT_THROW(
      {
        try {
          segment(p.mesh, o);
        } catch (const InvalidInput& e) {
          EXPECT_NE(std::string(e.what()).find("min_component_size"), std::string::npos);
          throw;
        }
      },
      InvalidInput);
}

TEST(Segment, MeanCombinationIsAvailable) {
  const auto p = make_patch(synth::FeatureKind::bump, 65);
  SegmentOptions o;
  o.combine = ScoreCombination::Mean;
  o.rotation = RotationMeasure::VertexNormals;
  o.threshold = 0.1;
  const auto r = segment(p.mesh, o);
  EXPECT_GT(iou(r.is_feature, p.feature_mask), 0.8);
}

TEST(SegmentErrors, NoVertexAboveThresholdSuggestsLowerThreshold) {
  // The max combination always reaches R = 1 at the normalisation scale; the
  // mean does not (the displacement peaks where the rotation vanishes).
  const auto p = make_patch(synth::FeatureKind::bump, 33);
  SegmentOptions o;
  o.combine = ScoreCombination::Mean;
  o.threshold = 0.999;
  try {
    segment(p.mesh, o);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no vertex"), std::string::npos) << m;
    EXPECT_NE(m.find("quantiles"), std::string::npos) << m;
    EXPECT_NE(m.find("median"), std::string::npos) << m;
    EXPECT_NE(m.find("lower threshold"), std::string::npos) << m;
  }
}

TEST(SegmentErrors, FlatPatchHasNoFeature) {
  const Mesh flat = synth::plane({.size_x = 1.0, .size_y = 1.0, .nx = 21, .ny = 21});
  try {
    segment(flat);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("no detail"), std::string::npos) << e.what();
  }
}

TEST(SegmentErrors, EveryVertexAboveThreshold) {
  // A closed sphere shrinks uniformly: every vertex scores about 1.
  const Mesh s = synth::sphere({.radius = 1.0, .subdivisions = 2});
  try {
    segment(s);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("every vertex"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("higher threshold"), std::string::npos) << e.what();
  }
}

TEST(SegmentErrors, InvalidOptionsAreNamed) {
  const auto p = make_patch(synth::FeatureKind::bump, 17);
  auto expect_named = [&](SegmentOptions o, const std::string& name) {
    try {
      segment(p.mesh, o);
      ADD_FAILURE() << "expected InvalidInput for " << name;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  expect_named({.lambda = 0.0}, "lambda");
  expect_named({.lambda = NAN}, "lambda");
  expect_named({.threshold = 1.0}, "threshold");
  expect_named({.threshold = -0.1}, "threshold");
  expect_named({.percentile = 0.0}, "percentile");
  expect_named({.min_component_size = 0}, "min_component_size");
  expect_named({.erode = -1}, "erode");
  expect_named({.dilate = -1}, "dilate");
  expect_named({.refine_fraction = 0.0}, "refine_fraction");
  expect_named({.refine_fraction = 1.0}, "refine_fraction");
  expect_named({.refine_rings = 0}, "refine_rings");
  expect_named({.refine_growth = -1.0}, "refine_growth");
  expect_named({.wall_angle_deg = 0.0}, "wall_angle_deg");
  expect_named({.num_threads = -1}, "num_threads");
  SegmentOptions bad_solver;
  bad_solver.solver = "nope";
  EXPECT_THROW(segment(p.mesh, bad_solver), SolverError);
}

TEST(SegmentErrors, InvalidMeshes) {
  auto p = make_patch(synth::FeatureKind::bump, 17);
  points(p.mesh)(5, 2) = std::nan("");
  EXPECT_THROW(segment(p.mesh), InvalidInput);
  EXPECT_THROW(segment(Mesh{}), InvalidInput);
}

TEST(SegmentEdgeCases, FeatureTouchingBoundaryIsReported) {
  // A Gaussian bump centred on the patch's left edge.
  Mesh m = synth::plane({.size_x = 1.0, .size_y = 1.0, .nx = 41, .ny = 41});
  auto P = points(m);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double dx = P(i, 0) + 0.5, dy = P(i, 1);
    P(i, 2) = 0.05 * std::exp(-(dx * dx + dy * dy) / (2 * 0.06 * 0.06));
  }
  const auto r = segment(m);
  ASSERT_FALSE(r.components.empty());
  bool touching = false;
  for (const auto& c : r.components) touching = touching || c.touches_boundary;
  EXPECT_TRUE(touching);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.front().find("feature component 0"), std::string::npos) << r.warnings.front();
  EXPECT_NE(r.warnings.front().find("touches the patch boundary"), std::string::npos);
  EXPECT_GT(r.diagnostics.removed_boundary, 0);
  for (const auto& loop : boundary_loops(m))
    for (int v : loop) EXPECT_FALSE(r.is_feature[static_cast<std::size_t>(v)]);
}

TEST(SegmentEdgeCases, SeveralComponentsAreSegmentedIndependently) {
  synth::BumpOptions o;
  o.patch = patch_options(33);
  o.count = 1;
  const auto a = synth::bump_patch(o);
  o.patch.seed = 7;
  const auto b = synth::bump_patch(o);
  const Mesh m = concatenate(a.mesh, b.mesh, {3.0, 0.0, 0.0});
  const auto r = segment(m);
  EXPECT_EQ(r.diagnostics.mesh_components, 2);
  EXPECT_EQ(r.diagnostics.boundary_loops, 2);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.front().find("2 connected component"), std::string::npos);
  ASSERT_EQ(r.components.size(), 2u);
  EXPECT_LT(r.components[0].vertices.back(), static_cast<int>(a.mesh.n_vertices()));
  EXPECT_GE(r.components[1].vertices.front(), static_cast<int>(a.mesh.n_vertices()));
  // Same result as segmenting each alone (normalisation is global, but both
  // patches carry an identical bump amplitude).
  const auto ra = segment(a.mesh);
  EXPECT_GT(iou(std::vector<std::uint8_t>(r.is_feature.begin(),
                                          r.is_feature.begin() + static_cast<long>(a.mesh.n_vertices())),
                ra.is_feature),
            0.9);
  SegmentOptions strict;
  strict.require_disk = true;
  EXPECT_THROW(segment(m, strict), TopologyError);
  EXPECT_NO_THROW(segment(a.mesh, strict));
}

TEST(SegmentEdgeCases, HolesAreBoundaries) {
  // A bump patch with the faces of a small square removed away from the bump.
  synth::BumpOptions o;
  o.patch = patch_options(49);
  o.count = 1;
  const auto p = synth::bump_patch(o);
  const Eigen::Vector2d c = p.features[0].center;
  const Eigen::Vector2d hole = c.x() > 0 ? Eigen::Vector2d(-0.3, 0.0) : Eigen::Vector2d(0.3, 0.0);
  const MatX3i F = faces(p.mesh);
  std::vector<int> keep;
  const auto P = points(p.mesh);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) centroid += P.row(F(f, k)).head<2>().transpose() / 3.0;
    if ((centroid - hole).cwiseAbs().maxCoeff() > 0.06) keep.push_back(static_cast<int>(f));
  }
  MatX3i F2(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t k = 0; k < keep.size(); ++k) F2.row(static_cast<Eigen::Index>(k)) = F.row(keep[k]);
  // Drop the vertices left without faces.
  std::vector<int> remap(static_cast<std::size_t>(P.rows()), -1);
  int used = 0;
  for (Eigen::Index f = 0; f < F2.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (remap[static_cast<std::size_t>(F2(f, k))] < 0) remap[static_cast<std::size_t>(F2(f, k))] = used++;
  MatX3 V2(used, 3);
  std::vector<std::uint8_t> mask2(static_cast<std::size_t>(used));
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const int j = remap[static_cast<std::size_t>(i)];
    if (j < 0) continue;
    V2.row(j) = P.row(i);
    mask2[static_cast<std::size_t>(j)] = p.feature_mask[static_cast<std::size_t>(i)];
  }
  for (Eigen::Index f = 0; f < F2.rows(); ++f)
    for (int k = 0; k < 3; ++k) F2(f, k) = remap[static_cast<std::size_t>(F2(f, k))];
  const Mesh m = make_mesh(V2, F2);
  const auto loops = boundary_loops(m);
  ASSERT_EQ(loops.size(), 2u);
  const auto r = segment(m);
  EXPECT_EQ(r.diagnostics.boundary_loops, 2);
  ASSERT_FALSE(r.warnings.empty());
  for (const auto& loop : loops)
    for (int v : loop) EXPECT_FALSE(r.is_feature[static_cast<std::size_t>(v)]);
  EXPECT_GT(iou(r.is_feature, mask2), 0.85);
  SegmentOptions strict;
  strict.require_disk = true;
  EXPECT_THROW(segment(m, strict), TopologyError);
}

TEST(Segment, QuantileNearestRank) {
  EXPECT_EQ(quantile({}, 0.5), 0.0);
  EXPECT_EQ(quantile({3, 1, 2}, 0.0), 1.0);
  EXPECT_EQ(quantile({3, 1, 2}, 0.5), 2.0);
  EXPECT_EQ(quantile({3, 1, 2}, 1.0), 3.0);
}

}  // namespace
}  // namespace blend
