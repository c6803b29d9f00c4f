// merge() and its options (libblend/merge/merge.h): every option checked
// before any work, named by its JSON path; the JSON form round-trips.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "libblend/core/errors.h"
#include "libblend/merge/json.h"
#include "libblend/merge/merge.h"

using namespace blend;

namespace {

std::string failing_option(const MergeOptions& o) {
  try {
    validate(o);
  } catch (const InvalidOption& e) {
    return e.option();
  }
  return "";
}

}  // namespace

TEST(MergeOptions, EveryBadOptionIsNamedByItsPath) {
  EXPECT_EQ(failing_option(MergeOptions{}), "");
  MergeOptions o;
  o.stitch.band = -0.1;
  EXPECT_EQ(failing_option(o), "stitch.band");
  o = {};
  o.stitch.relax_step = 0.0;
  EXPECT_EQ(failing_option(o), "stitch.relax_step");
  o = {};
  o.stitch.parameterize.arap.backend = "umfpack";
  EXPECT_EQ(failing_option(o), "stitch.parameterize.arap.backend");
  o = {};
  o.morph.refine_edge = -1.0;
  EXPECT_EQ(failing_option(o), "morph.refine_edge");
  o = {};
  o.morph.max_added_vertices = -5;
  EXPECT_EQ(failing_option(o), "morph.max_added_vertices");
}

TEST(MergeOptions, BadOptionsFailBeforeTheInputsAreRead) {
  // An empty transfer result would fail inside stitch(); the option comes first.
  MergeOptions o;
  o.stitch.band = std::nan("");
  try {
    merge(Mesh(), TransferResult{}, o);
    FAIL() << "no InvalidOption";
  } catch (const InvalidOption& e) {
    EXPECT_EQ(e.option(), "stitch.band");
  }
}

TEST(MergeOptions, JsonRoundTripAndStrictReading) {
  MergeOptions o;
  o.method = MergeMethod::Morph;
  o.refine_to_patch = true;
  o.morph.refine_edge = 0.25;
  o.stitch.band = 0.1;
  const nlohmann::json j = o;
  EXPECT_EQ(j["method"], "morph");
  EXPECT_EQ(j["stitch"]["band"], 0.1);
  const MergeOptions back = j.get<MergeOptions>();
  EXPECT_EQ(back.method, MergeMethod::Morph);
  EXPECT_TRUE(back.refine_to_patch);
  EXPECT_EQ(back.morph.refine_edge, 0.25);
  EXPECT_EQ(nlohmann::json(back), j);
  try {
    nlohmann::json::parse(R"({"morph": {"refine": 1}})").get<MergeOptions>();
    FAIL() << "no InvalidOption";
  } catch (const InvalidOption& e) {
    EXPECT_EQ(e.option(), "morph.refine");
  }
  EXPECT_THROW(nlohmann::json::parse(R"({"method": "glue"})").get<MergeOptions>(), InvalidOption);
}
