// libblend/pipeline/gates.h: quality gates on transfers that are good, and
// on ones that are not.
#include "libblend/pipeline/gates.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/transfer.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

using namespace blend;

namespace {

const GateResult& gate(const std::vector<GateResult>& gates, const std::string& name,
                       const std::string& message_part = "") {
  for (const auto& g : gates)
    if (g.name == name && g.message.find(message_part) != std::string::npos) return g;
  throw std::runtime_error("no gate " + name);
}

// Three bumps well inside a flat 1 × 1 patch, 2% of its size above z = 0.
Mesh bump_patch_above_plane() {
  synth::BumpOptions o;
  o.patch.resolution = 40;
  o.patch.size = 1.0;
  o.count = 3;
  o.amplitude = 0.06;
  o.sigma = 0.04;
  o.patch.seed = 3;
  Mesh m = synth::bump_patch(o).mesh;
  points(m).col(2).array() += 0.02;
  return m;
}

}  // namespace

TEST(Gates, FacingAwayShareOfAGridASphereAndACap) {
  EXPECT_EQ(facing_away_share(test::grid(5, 5)), 0.0);
  // A closed sphere has no mean normal: half of it counts as facing away.
  EXPECT_EQ(facing_away_share(test::icosphere(3)), 0.5);
  // The cap z > −0.5 of a unit sphere: the belt −0.5 < z < 0 faces below
  // the mean normal (+z); its area share is 0.5 / 1.5 of the cap's (area
  // 2π h on a unit sphere).
  const Mesh s = test::icosphere(4);
  const MatX3i F = faces(s);
  const auto X = points(s);
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if ((X.row(F(f, 0)) + X.row(F(f, 1)) + X.row(F(f, 2))).z() / 3 > -0.5)
      keep.push_back(static_cast<int>(f));
  MatX3i K(static_cast<Eigen::Index>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) K.row(static_cast<Eigen::Index>(i)) = F.row(keep[i]);
  EXPECT_NEAR(facing_away_share(make_mesh(MatX3(X), K)), 1.0 / 3.0, 0.02);
}

TEST(Gates, AGoodTransferPassesEveryGate) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 61, .ny = 61});
  const auto r = transfer(bump_patch_above_plane(), base);
  ASSERT_FALSE(r.gates.empty());
  for (const auto& g : r.gates) EXPECT_TRUE(g.passed) << g.name << ": " << g.message;
  EXPECT_FALSE(r.gates_failed());
  for (const auto& w : r.warnings) EXPECT_EQ(w.find("quality:"), std::string::npos) << w;
  // The values are what was measured: a flat patch on a plane flattens and
  // maps isometrically.
  EXPECT_LT(gate(r.gates, "flatten_area").value, 1.01);
  EXPECT_LT(gate(r.gates, "mapped_stretch").value, 1.01);
  EXPECT_EQ(gate(r.gates, "height_field").value, 0.0);
}

TEST(Gates, TightThresholdsFailAndSaySoInTheWarnings) {
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 61, .ny = 61});
  TransferOptions o;
  o.quality.max_feature_share = 0.01;
  const auto r = transfer(bump_patch_above_plane(), base, {}, o);
  EXPECT_TRUE(r.gates_failed());
  const auto& g = gate(r.gates, "feature_share");
  EXPECT_FALSE(g.passed);
  EXPECT_GT(g.value, 0.01);
  bool warned = false;
  for (const auto& w : r.warnings) warned = warned || w.rfind("quality: feature_share:", 0) == 0;
  EXPECT_TRUE(warned);
  // Disabled: no gate at all.
  o.quality.enabled = false;
  EXPECT_TRUE(transfer(bump_patch_above_plane(), base, {}, o).gates.empty());
}

TEST(Gates, AFoldedPatchIsNamedAsNoHeightField) {
  // A bump patch whose outer ring is folded back under itself (a mushroom):
  // about a third of its area faces down.
  Mesh patch = bump_patch_above_plane();
  auto P = points(patch);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const double r = std::hypot(P(i, 0), P(i, 1));
    if (r > 0.3) {
      // Fold across the circle r = 0.3: r → 0.3 − (r − 0.3) · 0.5, below.
      const double s = (0.3 - 0.5 * (r - 0.3)) / r;
      P(i, 0) *= s;
      P(i, 1) *= s;
      P(i, 2) -= 0.2 * (r - 0.3);
    }
  }
  const Mesh base = synth::plane({.size_x = 3, .size_y = 3, .nx = 61, .ny = 61});
  const double away = facing_away_share(patch);
  EXPECT_GT(away, 0.1);
  try {
    const auto r = transfer(patch, base);
    const auto& g = gate(r.gates, "height_field");
    EXPECT_FALSE(g.passed);
    EXPECT_NE(g.message.find("no height field"), std::string::npos) << g.message;
  } catch (const Error& e) {
    // A later stage may fail on it: then the error names the likely cause.
    EXPECT_NE(std::string(e.what()).find("no height field"), std::string::npos) << e.what();
  }
}

TEST(Gates, ThresholdsAreValidatedAndRoundTripThroughJson) {
  TransferOptions o;
  o.quality.max_area_distortion = 0.5;
  try {
    validate(o);
    FAIL() << "expected InvalidOption";
  } catch (const InvalidOption& e) {
    EXPECT_EQ(e.option(), "quality.max_area_distortion");
  }
  o.quality.max_area_distortion = 3.5;
  o.quality.max_flips = 2;
  const nlohmann::json j = o;
  const auto back = j.get<TransferOptions>();
  EXPECT_EQ(back.quality.max_area_distortion, 3.5);
  EXPECT_EQ(back.quality.max_flips, 2);
  EXPECT_THROW(nlohmann::json::parse(R"({"quality": {"max_flip": 1}})").get<TransferOptions>(),
               InvalidInput);
}
