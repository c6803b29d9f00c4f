// blend segment / thinplate / fit from the command line.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "io/mesh_io.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/thinplate.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using blend::test::run_blend;

namespace {

class CliPipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs each test in its own process, in parallel.
    dir_ = fs::temp_directory_path() / ("blend-cli-pipeline-" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // The demo writes a blade base and a bump patch placed off its leading edge.
    const auto r = run_blend("-q demo --patch-resolution 33 --out " + (dir_ / "demo").string());
    ASSERT_EQ(r.code, 0) << r.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static fs::path dir_;
};
fs::path CliPipeline::dir_;

nlohmann::json read(const std::string& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST_F(CliPipeline, SegmentWritesScoresAndLabelsAndAReport) {
  const auto r = run_blend("-q segment --patch " + path("demo/patch.ply") + " --out " +
                           path("seg.ply") + " --report " + path("seg.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto R = blend::io::read_vertex_scalar(path("seg.ply"), "R");
  ASSERT_TRUE(R.has_value());
  EXPECT_EQ(R->size(), 33u * 33u);
  for (double x : *R) {
    EXPECT_GE(x, 0.0);
    EXPECT_LE(x, 1.0);
  }
  // The whole split follows each bump down its tail, where neighbouring
  // bumps meet: at most one feature component per generated bump, at least one.
  const auto j = read(path("seg.json"));
  const auto truth = read(path("demo/patch-truth.json"));
  EXPECT_GE(j["segmentation"]["component_count"].get<int>(), 1);
  EXPECT_LE(j["segmentation"]["component_count"].get<size_t>(), truth["features"].size());
  EXPECT_GT(j["segmentation"]["capture_passes"].get<int>(), 0);
  EXPECT_EQ(j["segmentation"]["feature_vertices"].get<int>() +
                j["segmentation"]["smooth_vertices"].get<int>(),
            33 * 33);
}

TEST_F(CliPipeline, SegmentRefinementCanBeSwitchedOffAndIsChecked) {
  const auto on = run_blend("-q segment --patch " + path("demo/patch.ply") + " --out " +
                            path("seg-on.ply") + " --report " + path("seg-on.json"));
  ASSERT_EQ(on.code, 0) << on.output;
  const auto off = run_blend("-q segment --no-refine --patch " + path("demo/patch.ply") +
                             " --out " + path("seg-off.ply") + " --report " + path("seg-off.json"));
  ASSERT_EQ(off.code, 0) << off.output;
  const auto jon = read(path("seg-on.json")), joff = read(path("seg-off.json"));
  EXPECT_EQ(jon["options"]["split"], "whole");
  EXPECT_TRUE(jon["segmentation"]["refined"].get<bool>());
  EXPECT_EQ(joff["options"]["split"], "paper");
  EXPECT_FALSE(joff["segmentation"]["refined"].get<bool>());
  EXPECT_EQ(joff["segmentation"]["refine_added"].get<int>(), 0);
  EXPECT_EQ(joff["segmentation"]["refine_removed"].get<int>(), 0);
  // Both find one component per generated bump.
  const auto truth = read(path("demo/patch-truth.json"));
  EXPECT_EQ(joff["segmentation"]["component_count"], truth["features"].size());

  const std::string bad = path("seg-bad.ply");
  const auto r = run_blend("segment --refine-fraction 1.5 --patch " + path("demo/patch.ply") +
                           " --out " + bad);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("refine_fraction"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(bad));
}

TEST_F(CliPipeline, ThresholdAboveEveryScoreIsInvalidInputWithQuantiles) {
  const auto r = run_blend("segment --patch " + path("demo/patch.ply") + " --threshold 0.999 --out " +
                           path("none.ply"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("quantile"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("none.ply")));
}

TEST_F(CliPipeline, ThinPlateThenFitLandsOnTheBase) {
  ASSERT_EQ(run_blend("-q thinplate --patch " + path("demo/patch.ply") + " --out " + path("tp.ply"))
                .code,
            0);
  const auto r = run_blend("-q fit --patch " + path("tp.ply") + " --base " + path("demo/base.ply") +
                           " --out " + path("fitted.ply") + " --report " + path("fit.json") +
                           " --uv-out " + path("uv"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = read(path("fit.json"));
  EXPECT_EQ(j["fit"]["map"]["outside"], 0);
  EXPECT_EQ(j["fit"]["parameterize_patch"]["flipped"], 0);
  EXPECT_EQ(j["fit"]["parameterize_region"]["flipped"], 0);
  EXPECT_TRUE(fs::exists(path("uv/patch-uv.obj")));
  EXPECT_TRUE(fs::exists(path("uv/region-uv.obj")));
  // The fitted thin-plate has the thin-plate's connectivity.
  const auto tp = blend::io::read_mesh(path("tp.ply"));
  const auto fitted = blend::io::read_mesh(path("fitted.ply"));
  EXPECT_EQ(fitted.n_vertices(), tp.n_vertices());
  EXPECT_EQ(fitted.n_faces(), tp.n_faces());
}

TEST_F(CliPipeline, ThinPlateOnMultigridMatchesCholmod) {
  ASSERT_EQ(run_blend("-q thinplate --patch " + path("demo/patch.ply") + " --out " + path("tp.ply"))
                .code,
            0);
  const auto r = run_blend("-q thinplate --thinplate-solver mg-pcg --patch " +
                           path("demo/patch.ply") + " --out " + path("tp-mg.ply"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto a = blend::io::read_mesh(path("tp.ply"));
  const auto b = blend::io::read_mesh(path("tp-mg.ply"));
  ASSERT_EQ(a.n_vertices(), b.n_vertices());
  double worst = 0.0;
  for (auto v : a.vertices()) worst = std::max(worst, double((a.point(v) - b.point(v)).norm()));
  EXPECT_LT(worst, 1e-6 * blend::bounding_box_diagonal(a));
  // --mg-direct-size reaches the thin-plate (echoed in the report) and the
  // fill agrees either way (the library's test checks which path ran).
  for (const char* size : {"", " --mg-direct-size 0"}) {
    const auto m = run_blend(std::string("-q thinplate --thinplate-solver mg-pcg") + size +
                             " --patch " + path("demo/patch.ply") + " --out " + path("tp-mg0.ply") +
                             " --report " + path("tp.json"));
    ASSERT_EQ(m.code, 0) << m.output;
    const auto j = read(path("tp.json"));
    EXPECT_EQ(j.at("options").at("thin_plate").at("multigrid_direct_size").get<int>(),
              *size ? 0 : blend::ThinPlateOptions{}.multigrid_direct_size);
    const auto c = blend::io::read_mesh(path("tp-mg0.ply"));
    double w = 0.0;
    for (auto v : a.vertices()) w = std::max(w, double((a.point(v) - c.point(v)).norm()));
    EXPECT_LT(w, 1e-6 * blend::bounding_box_diagonal(a)) << size;
  }
  EXPECT_NE(run_blend("thinplate --mg-direct-size -1 --patch " + path("demo/patch.ply") +
                      " --out " + path("x.ply"))
                .code,
            0);
  EXPECT_FALSE(fs::exists(path("x.ply")));
  // An unknown backend is refused by the command line, with the choices.
  const auto bad = run_blend("thinplate --thinplate-solver nope --patch " + path("demo/patch.ply") +
                             " --out " + path("x.ply"));
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.output.find("mg-pcg"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(path("x.ply")));
}

TEST_F(CliPipeline, FitErrorsAreClear) {
  // Stretch models need the Ceres aligner.
  auto r = run_blend("fit --patch " + path("demo/patch.ply") + " --base " + path("demo/base.ply") +
                     " --model stretch --out " + path("x.ply"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("--model (fit.align.model)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("needs align_method 'ceres'"), std::string::npos) << r.output;
  // A reference file that is not JSON.
  {
    std::ofstream f(path("refs.json"));
    f << "not json";
  }
  r = run_blend("fit --patch " + path("demo/patch.ply") + " --base " + path("demo/base.ply") +
                " --refs " + path("refs.json") + " --out " + path("x.ply"));
  EXPECT_EQ(r.code, 5) << r.output;
  EXPECT_NE(r.output.find("refs.json"), std::string::npos) << r.output;
  // An out-of-range reference.
  {
    std::ofstream f(path("refs2.json"));
    f << R"({"references": [{"patch": 0, "base": 0}, {"patch": 99999, "base": 1}]})";
  }
  r = run_blend("fit --patch " + path("demo/patch.ply") + " --base " + path("demo/base.ply") +
                " --refs " + path("refs2.json") + " --out " + path("x.ply"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("placement:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("x.ply")));
}

TEST_F(CliPipeline, CompareRunsEveryMethodAndTransferReportsMetrics) {
  const auto r = run_blend("-q compare --patch " + path("demo/patch.ply") + " --base " +
                           path("demo/base.ply") + " --methods arap,biharmonic --json " +
                           path("cmp.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("arap"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("biharmonic"), std::string::npos) << r.output;
  const auto j = read(path("cmp.json"));
  const std::string text = j.dump();
  EXPECT_NE(text.find("arap"), std::string::npos);
  EXPECT_NE(text.find("biharmonic"), std::string::npos);
  // blend transfer --report carries the distortion metrics.
  const auto t = run_blend("-q transfer --patch " + path("demo/patch.ply") + " --base " +
                           path("demo/base.ply") + " --out " + path("blended.ply") +
                           " --report " + path("transfer.json"));
  ASSERT_EQ(t.code, 0) << t.output;
  const auto rep = read(path("transfer.json"));
  ASSERT_TRUE(rep.contains("metrics")) << rep.dump().substr(0, 400);
  EXPECT_FALSE(rep["metrics"].contains("error")) << rep["metrics"].dump();
}

TEST_F(CliPipeline, TransferAndersonOptionIsReportedAndChecked) {
  auto transfer = [&](const std::string& extra, const std::string& name) {
    return run_blend("-q transfer --patch " + path("demo/patch.ply") + " --base " +
                     path("demo/base.ply") + " --out " + path(name + ".ply") + " --report " +
                     path(name + ".json") + " " + extra);
  };
  ASSERT_EQ(transfer("", "accelerated").code, 0);
  ASSERT_EQ(transfer("--anderson 0 --tolerance 1e-9 --max-iterations 2000", "plain").code, 0);
  ASSERT_EQ(transfer("--tolerance 1e-9 --max-iterations 2000", "tight").code, 0);
  const auto a = read(path("accelerated.json"));
  const auto p = read(path("plain.json"));
  const auto t = read(path("tight.json"));
  EXPECT_EQ(a["options"]["reconstruct"]["arap"]["anderson"], 5);
  EXPECT_EQ(p["options"]["reconstruct"]["arap"]["anderson"], 0);
  // To a tight tolerance the accelerated ARAP needs fewer iterations and
  // ends at (at most about) the same energy.
  const int it_plain = p["diagnostics"]["reconstruct"]["iterations"];
  const int it_tight = t["diagnostics"]["reconstruct"]["iterations"];
  EXPECT_LT(it_tight, it_plain);
  const double e_plain = p["diagnostics"]["reconstruct"]["energy_final"];
  const double e_tight = t["diagnostics"]["reconstruct"]["energy_final"];
  EXPECT_LE(e_tight, e_plain * (1.0 + 1e-6));
  // Out of range: an invalid option (exit 3), named, before any work.
  const auto bad = transfer("--anderson 51", "bad");
  EXPECT_EQ(bad.code, 3) << bad.output;
  EXPECT_NE(bad.output.find("--anderson"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(path("bad.ply")));
}
