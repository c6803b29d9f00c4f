// The pipeline's options as a whole: their JSON form (libblend/pipeline/json.h)
// and validate() (libblend/pipeline/transfer.h).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "libblend/core/errors.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/transfer.h"

using namespace blend;
using nlohmann::json;

namespace {

// The option path an InvalidOption names, or "" when `fn` does not throw one.
template <typename Fn>
std::string failing_option(Fn&& fn) {
  try {
    fn();
  } catch (const InvalidOption& e) {
    return e.option();
  }
  return "";
}

TransferOptions non_default_options() {
  TransferOptions o;
  o.solver = "ldlt";
  o.num_threads = 3;
  o.segment.threshold = 0.2;
  o.segment.rotation = RotationMeasure::VertexNormals;
  o.thin_plate.method = ThinPlateMethod::Split;
  o.thin_plate.mass = MassType::Barycentric;
  o.fit.region.method = RegionMethod::Rings;
  o.fit.region.seed_radius = {0.5, 0.25};
  o.fit.align_method = AlignMethod::Ceres;
  o.fit.align.model = solvers::AlignModel::stretch;
  o.fit.align.warp_box = Eigen::AlignedBox2d(Eigen::Vector2d(-1, -2), Eigen::Vector2d(3, 4));
  o.fit.parameterize.arap.energy = solvers::ParamEnergy::symmetric_dirichlet;
  o.reconstruct.method = "biharmonic";
  o.reconstruct.arap.energy = solvers::ArapEnergy::Spokes;
  o.reconstruct.arap.tolerance = 1e-9;
  o.reconstruct.arap_initial_guess = ArapInitialGuess::Rest;
  o.reconstruct.lattice.priority = LatticePriority::Quadric;
  o.reconstruct.parameters = {{"detail_scale", 0.5}};
  o.reconstruct.blend = BoundaryBlend::On;
  return o;
}

}  // namespace

TEST(OptionsJson, RoundTripKeepsEveryValue) {
  const TransferOptions o = non_default_options();
  const json j = o;
  const TransferOptions back = j.get<TransferOptions>();
  EXPECT_EQ(json(back), j);
  // Spot checks against the struct, so the test does not only compare the
  // serializer with itself.
  EXPECT_EQ(j["solver"], "ldlt");
  EXPECT_EQ(j["segment"]["rotation"], "vertex-normals");
  EXPECT_EQ(j["thin_plate"]["method"], "split");
  EXPECT_EQ(j["fit"]["align"]["model"], "stretch");
  EXPECT_EQ(j["fit"]["align"]["warp_box"]["max"][1], 4.0);
  EXPECT_EQ(back.fit.align.warp_box.min().y(), -2.0);
  EXPECT_EQ(back.fit.region.seed_radius, (std::vector<double>{0.5, 0.25}));
  EXPECT_EQ(back.reconstruct.arap.energy, solvers::ArapEnergy::Spokes);
  EXPECT_EQ(back.reconstruct.parameters.at("detail_scale"), 0.5);
  EXPECT_EQ(back.reconstruct.blend, BoundaryBlend::On);
  EXPECT_EQ(j["fit"]["parameterize"]["arap"]["energy"], "symmetric-dirichlet");
}

TEST(OptionsJson, PartialObjectKeepsTheNestedDefaults) {
  // FitOptions gives its parameterization an LSCM start and Anderson 5, and
  // ReconstructOptions its ARAP a tolerance of 1e-6: defaults of the parent,
  // not of the nested type. A partial JSON must keep them.
  const TransferOptions o = json::parse(R"({"fit": {"parameterize": {"arap": {"max_iterations": 7}}},
                                            "reconstruct": {"arap": {"max_iterations": 9}}})")
                                .get<TransferOptions>();
  EXPECT_EQ(o.fit.parameterize.arap.max_iterations, 7);
  EXPECT_EQ(o.fit.parameterize.arap.init, solvers::ArapInit::lscm);
  EXPECT_EQ(o.fit.parameterize.arap.anderson, 5);
  EXPECT_EQ(o.reconstruct.arap.max_iterations, 9);
  EXPECT_EQ(o.reconstruct.arap.tolerance, 1e-6);
  EXPECT_EQ(o.reconstruct.arap.anderson, 5);
  EXPECT_EQ(o.segment.solver, SegmentOptions{}.solver);
  // The empty object is the default options.
  EXPECT_EQ(json(json::object().get<TransferOptions>()), json(TransferOptions{}));
}

TEST(OptionsJson, BadKeysTypesAndNamesAreNamedByTheirPath) {
  auto parse = [](const char* text) {
    return failing_option([&] { json::parse(text).get<TransferOptions>(); });
  };
  EXPECT_EQ(parse(R"({"reconstruct": {"arap": {"tolerence": 1}}})"), "reconstruct.arap.tolerence");
  EXPECT_EQ(parse(R"({"segment": {"threshold": "high"}})"), "segment.threshold");
  EXPECT_EQ(parse(R"({"fit": {"region": {"method": "flood"}}})"), "fit.region.method");
  EXPECT_EQ(parse(R"({"fit": {"max_growths": 2.5}})"), "fit.max_growths");
  EXPECT_EQ(parse(R"({"thin_plate": 3})"), "thin_plate");
  EXPECT_EQ(parse(R"({"fit": {"align": {"warp_box": [1, 2]}}})"), "fit.align.warp_box");
  // An integer-valued float is an integer.
  EXPECT_EQ(json::parse(R"({"fit": {"max_growths": 2.0}})").get<TransferOptions>().fit.max_growths, 2);
  try {
    json::parse(R"({"fit": {"region": {"method": "flood"}}})").get<TransferOptions>();
    FAIL();
  } catch (const InvalidOption& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("rings"), std::string::npos) << what;     // lists the choices
    EXPECT_NE(what.find("geodesic"), std::string::npos) << what;
  }
}

TEST(OptionsJson, WithoutTimingsDropsOnlyTimingKeys) {
  const json j = json::parse(R"({"seconds": 1, "a": {"seconds_total": 2, "solve_seconds": 3,
                                 "iterations": 4, "b": [{"seconds": 5, "c": 6}]}})");
  EXPECT_EQ(without_timings(j), json::parse(R"({"a": {"iterations": 4, "b": [{"c": 6}]}})"));
}

TEST(ValidateOptions, DefaultsAreValid) {
  EXPECT_NO_THROW(validate(TransferOptions{}));
  EXPECT_NO_THROW(validate(non_default_options()));
}

TEST(ValidateOptions, EveryStageNamesItsBadOption) {
  auto bad = [](auto&& edit) {
    TransferOptions o;
    edit(o);
    return failing_option([&] { validate(o); });
  };
  EXPECT_EQ(bad([](TransferOptions& o) { o.reconstruct.arap.tolerance = -1; }),
            "reconstruct.arap.tolerance");
  EXPECT_EQ(bad([](TransferOptions& o) { o.segment.threshold = 1.0; }), "segment.threshold");
  EXPECT_EQ(bad([](TransferOptions& o) { o.thin_plate.tolerance = 0.0; }), "thin_plate.tolerance");
  EXPECT_EQ(bad([](TransferOptions& o) { o.fit.auto_references.k = 1; }), "fit.auto_references.k");
  EXPECT_EQ(bad([](TransferOptions& o) { o.fit.parameterize.arap.step_fraction = 1.0; }),
            "fit.parameterize.arap.step_fraction");
  EXPECT_EQ(bad([](TransferOptions& o) { o.fit.align.warp_cells = 65; }), "fit.align.warp_cells");
  EXPECT_EQ(bad([](TransferOptions& o) { o.fit.align.model = solvers::AlignModel::scale; }),
            "fit.align.model");  // a scale model needs the Ceres alignment
  EXPECT_EQ(bad([](TransferOptions& o) { o.reconstruct.lattice.ratio = 0.0; }),
            "reconstruct.lattice.ratio");
  EXPECT_EQ(bad([](TransferOptions& o) { o.reconstruct.blend_width = std::nan(""); }),
            "reconstruct.blend_width");
  EXPECT_EQ(bad([](TransferOptions& o) { o.reconstruct.method = "none-such"; }),
            "reconstruct.method");
  EXPECT_EQ(bad([](TransferOptions& o) { o.reconstruct.tail_anchor_fraction = 1.0; }),
            "reconstruct.tail_anchor_fraction");
  EXPECT_EQ(bad([](TransferOptions& o) { o.reconstruct.tail_anchor_fraction = -0.1; }),
            "reconstruct.tail_anchor_fraction");
  EXPECT_EQ(bad([](TransferOptions& o) { o.solver = "umfpack"; }), "solver");
  EXPECT_EQ(bad([](TransferOptions& o) { o.segment.solver = "umfpack"; }), "segment.solver");
  EXPECT_EQ(bad([](TransferOptions& o) { o.num_threads = -1; }), "num_threads");
  EXPECT_EQ(bad([](TransferOptions& o) { o.segment.num_threads = -1; }), "segment.num_threads");
  EXPECT_EQ(bad([](TransferOptions& o) { o.thin_plate.num_threads = -2; }),
            "thin_plate.num_threads");
  // The top-level solver overrides the stages' own: a bad stage backend
  // under a good global one is not used, so it is not an error.
  EXPECT_EQ(bad([](TransferOptions& o) {
              o.segment.solver = "umfpack";
              o.solver = "cholmod";
            }),
            "");
}

TEST(ValidateOptions, ResolveAppliesOneSolverAndThreadCountToEveryStage) {
  TransferOptions o;
  o.solver = "mg-pcg";
  o.num_threads = 2;
  const TransferOptions r = resolve(o);
  EXPECT_EQ(r.segment.solver, "mg-pcg");
  EXPECT_EQ(r.segment.refine_solver, "mg-pcg");
  EXPECT_EQ(r.thin_plate.solver, "mg-pcg");
  EXPECT_EQ(r.fit.parameterize.arap.backend, "mg-pcg");
  EXPECT_EQ(r.reconstruct.solver, "mg-pcg");
  EXPECT_EQ(r.fit.parameterize.arap.threads, 2);
  EXPECT_EQ(r.reconstruct.num_threads, 2);
  EXPECT_EQ(r.segment.num_threads, 2);
  EXPECT_EQ(r.thin_plate.num_threads, 2);
  // Empty: every stage keeps its own default.
  const TransferOptions d = resolve(TransferOptions{});
  EXPECT_EQ(d.segment.solver, SegmentOptions{}.solver);
  EXPECT_EQ(d.thin_plate.solver, ThinPlateOptions{}.solver);
}

TEST(ValidateOptions, BadOptionsFailBeforeAnyStageRuns) {
  // An empty patch would fail the first stage; the bad option must be what
  // is reported, and no stage may have started (no progress line).
  TransferOptions o;
  o.reconstruct.arap.tolerance = -1;
  int lines = 0;
  o.progress = [&](const std::string&) { ++lines; };
  EXPECT_EQ(failing_option([&] { transfer(Mesh(), Mesh(), {}, o); }), "reconstruct.arap.tolerance");
  EXPECT_EQ(lines, 0);
  EXPECT_EQ(failing_option([&] { prepare_transfer(Mesh(), Mesh(), {}, o); }),
            "reconstruct.arap.tolerance");
}
