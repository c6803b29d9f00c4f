// blend transfer / compare against the library: the program only translates,
// so the same options give the same bytes and the same JSON from both.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "io/mesh_io.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/transfer.h"
#include "tests/test_support.h"

// The program runs OpenBLAS on one thread (experiments/main.cpp); the C++
// side of a bytes comparison does the same, since a multi-threaded BLAS in
// CHOLMOD's supernodal steps may round differently.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace fs = std::filesystem;
using blend::test::run_blend;
using nlohmann::json;

namespace {

class CliTransferApi : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // The program runs CHOLMOD's BLAS on one thread unless OPENBLAS_NUM_THREADS
    // says otherwise (experiments/main.cpp); a factorization's rounding may
    // depend on the BLAS thread count, so the C++ side here does the same.
    if (openblas_set_num_threads != nullptr && std::getenv("OPENBLAS_NUM_THREADS") == nullptr)
      openblas_set_num_threads(1);
    dir_ = fs::temp_directory_path() / ("blend-cli-transfer-api-" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const auto r = run_blend("-q demo --no-scratch --patch-resolution 25 --out " +
                             (dir_ / "demo").string());
    ASSERT_EQ(r.code, 0) << r.output;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static std::string inputs() {
    return " --patch " + path("demo/patch.ply") + " --base " + path("demo/base.ply");
  }
  static fs::path dir_;
};
fs::path CliTransferApi::dir_;

json read(const std::string& p) {
  std::ifstream in(p);
  return json::parse(in);
}

std::string file_contents(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST_F(CliTransferApi, SameOptionsGiveTheSameBytesAndJsonFromCppAndTheProgram) {
  const auto r = run_blend("-q transfer" + inputs() + " --method arap --threshold 0.1 --dilate 1" +
                           " --tolerance 1e-7 --out " + path("cli.ply") + " --report " +
                           path("cli.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const json report = read(path("cli.json"));
  // The same options from C++: the program's defaults are the library's.
  blend::TransferOptions o;
  o.reconstruct.method = "arap";
  o.segment.threshold = 0.1;
  o.segment.dilate = 1;
  o.reconstruct.arap.tolerance = 1e-7;
  EXPECT_EQ(report["options"], json(o));
  const blend::Mesh patch = blend::io::read_mesh(path("demo/patch.ply"));
  const blend::Mesh base = blend::io::read_mesh(path("demo/base.ply"));
  const blend::TransferResult t = blend::transfer(patch, base, {}, o);
  blend::io::write_mesh(t.blended, path("cpp.ply"));
  EXPECT_EQ(file_contents(path("cpp.ply")), file_contents(path("cli.ply")));
  // Diagnostics agree exactly except for the wall-clock times.
  json d = t;
  d.erase("seconds");
  EXPECT_EQ(blend::without_timings(report["diagnostics"]), blend::without_timings(d));
  // And the report's options feed the program back: the same bytes again.
  std::ofstream(path("options.json")) << report["options"].dump();
  const auto again = run_blend("-q transfer" + inputs() + " --options " + path("options.json") +
                               " --out " + path("again.ply"));
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(file_contents(path("again.ply")), file_contents(path("cli.ply")));
}

TEST_F(CliTransferApi, BadOptionsFailBeforeAnyWorkNamingTheFlag) {
  // The inputs do not exist: an option error must come first (exit 3, not
  // the file error's 5), and nothing is written.
  const std::string missing = " --patch " + path("nope.ply") + " --base " + path("nope.ply");
  const auto tol = run_blend("transfer" + missing + " --tolerance -1 --out " + path("x.ply"));
  EXPECT_EQ(tol.code, 3) << tol.output;
  EXPECT_NE(tol.output.find("--tolerance"), std::string::npos) << tol.output;
  EXPECT_NE(tol.output.find("reconstruct.arap.tolerance"), std::string::npos) << tol.output;
  EXPECT_FALSE(fs::exists(path("x.ply")));
  for (const std::string bad :
       {"--threshold 1.5", "--anderson 99", "--blend-width 0", "--solver umfpack",
        "--method none-such", "--arap-init sideways", "--param detail_scale=abc",
        "--lattice-ratio 2"}) {
    const auto res = run_blend("transfer" + missing + " " + bad + " --out " + path("x.ply"));
    EXPECT_EQ(res.code, 3) << bad << ": " << res.output;
    EXPECT_NE(res.output.find(bad.substr(0, bad.find(' '))), std::string::npos) << res.output;
  }
  const auto cmp = run_blend("compare" + missing + " --methods arap,none-such");
  EXPECT_EQ(cmp.code, 3) << cmp.output;
  EXPECT_NE(cmp.output.find("none-such"), std::string::npos) << cmp.output;
}

TEST_F(CliTransferApi, EveryRegisteredSolverRunsTheWholeTransfer) {
  for (const std::string solver : {"multigrid", "mg-pcg", "counting-cholmod"}) {
    const auto r = run_blend("-q transfer" + inputs() + " --solver " + solver + " --out " +
                             path("s-" + solver + ".ply") + " --report " +
                             path("s-" + solver + ".json"));
    ASSERT_EQ(r.code, 0) << solver << ": " << r.output;
    const json j = read(path("s-" + solver + ".json"));
    EXPECT_EQ(j["options"]["solver"], solver);
    EXPECT_EQ(j["diagnostics"]["reconstruct"]["flipped_smooth_faces"], 0) << solver;
  }
}

TEST_F(CliTransferApi, CompareSegmentsAndFitsOnce) {
  const auto r = run_blend("-q compare" + inputs() + " --methods arap,biharmonic,lattice --json " +
                           path("cmp.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const json j = read(path("cmp.json"));
  ASSERT_EQ(j["rows"].size(), 3u);
  const double prepare = j["prepare_seconds"].get<double>();
  EXPECT_GT(prepare, 0.0);
  // Every row carries the one preparation's stage times, bit for bit: the
  // segmentation and the fit ran once, not once per method.
  for (const auto& row : j["rows"]) {
    EXPECT_EQ(row["stage_seconds"]["prepare"].get<double>(), prepare) << row["method"];
    EXPECT_EQ(row["stage_seconds"]["segment"], j["rows"][0]["stage_seconds"]["segment"]);
    EXPECT_EQ(row["stage_seconds"]["fit"], j["rows"][0]["stage_seconds"]["fit"]);
  }
  EXPECT_NE(j["rows"][0]["shape_rms"], j["rows"][1]["shape_rms"]);
}

TEST_F(CliTransferApi, FitFlagsReachTheTransferAndTheCeresStretchAlignmentRuns) {
  const auto r = run_blend("-q transfer" + inputs() +
                           " --align ceres --model stretch --stretch 0.5 --loss huber"
                           " --ref-strategy spread --auto-refs 16 --max-growths 6 --out " +
                           path("ceres.ply") + " --report " + path("ceres.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const json j = read(path("ceres.json"));
  EXPECT_EQ(j["options"]["fit"]["align_method"], "ceres");
  EXPECT_EQ(j["options"]["fit"]["align"]["model"], "stretch");
  EXPECT_EQ(j["options"]["fit"]["align"]["stretch_weight"], 0.5);
  EXPECT_EQ(j["options"]["fit"]["align"]["loss"], "huber");
  EXPECT_EQ(j["options"]["fit"]["auto_references"]["k"], 16);
  EXPECT_EQ(j["diagnostics"]["fit"]["references"]["count"], 16);
  // The same options from C++ give the same bytes: the program only
  // translates.
  blend::TransferOptions o;
  o.fit.align_method = blend::AlignMethod::Ceres;
  o.fit.align.model = blend::solvers::AlignModel::stretch;
  o.fit.align.stretch_weight = 0.5;
  o.fit.align.loss = blend::solvers::AlignLoss::huber;
  o.fit.auto_references.k = 16;
  o.fit.max_growths = 6;
  EXPECT_EQ(j["options"], json(o));
  const blend::TransferResult t = blend::transfer(blend::io::read_mesh(path("demo/patch.ply")),
                                                  blend::io::read_mesh(path("demo/base.ply")), {}, o);
  EXPECT_TRUE(t.fit.alignment.converged) << t.fit.alignment.message;
  blend::io::write_mesh(t.blended, path("ceres-cpp.ply"));
  EXPECT_EQ(file_contents(path("ceres-cpp.ply")), file_contents(path("ceres.ply")));
  // A stretch model without Ceres is refused, naming the flag.
  const auto bad = run_blend("transfer" + inputs() + " --model stretch --out " + path("x.ply"));
  EXPECT_EQ(bad.code, 3) << bad.output;
  EXPECT_NE(bad.output.find("--model"), std::string::npos) << bad.output;
}

TEST_F(CliTransferApi, StrictTurnsAFailedGateIntoExitSevenAndWritesNoMesh) {
  std::ofstream(path("tight.json")) << R"({"quality": {"max_feature_share": 0.001}})";
  const std::string args = "transfer" + inputs() + " --options " + path("tight.json");
  const auto lax = run_blend(args + " --out " + path("lax.ply"));
  EXPECT_EQ(lax.code, 0) << lax.output;
  EXPECT_NE(lax.output.find("warning: quality: feature_share"), std::string::npos) << lax.output;
  EXPECT_TRUE(fs::exists(path("lax.ply")));
  const auto strict =
      run_blend(args + " --strict --out " + path("strict.ply") + " --report " + path("strict.json"));
  EXPECT_EQ(strict.code, 7) << strict.output;
  EXPECT_NE(strict.output.find("quality gate feature_share failed"), std::string::npos)
      << strict.output;
  EXPECT_FALSE(fs::exists(path("strict.ply")));
  const json j = read(path("strict.json"));
  EXPECT_TRUE(j["rejected"].get<bool>());
  EXPECT_TRUE(j["outputs"].empty());
  bool failed = false;
  for (const auto& g : j["diagnostics"]["gates"])
    failed = failed || (g["name"] == "feature_share" && !g["passed"].get<bool>());
  EXPECT_TRUE(failed);
  // With the default thresholds the demo passes --strict.
  const auto ok = run_blend("-q transfer" + inputs() + " --strict --out " + path("ok.ply"));
  EXPECT_EQ(ok.code, 0) << ok.output;
}

TEST_F(CliTransferApi, RepairFlagFixesAMessyInputBeforeTheTransfer) {
  // The demo patch with an isolated vertex, as published scans often have.
  blend::Mesh messy = blend::io::read_mesh(path("demo/patch.ply"));
  messy.add_vertex(blend::Mesh::Point(5.0, 5.0, 5.0));
  blend::io::write_mesh(messy, path("messy.obj"));
  const std::string args =
      "transfer --patch " + path("messy.obj") + " --base " + path("demo/base.ply");
  const auto refused = run_blend(args + " --out " + path("messy-out.ply"));
  EXPECT_EQ(refused.code, 3) << refused.output;
  EXPECT_NE(refused.output.find("isolated"), std::string::npos) << refused.output;
  const auto fixed = run_blend(args + " --repair --out " + path("fixed-out.ply") + " --report " +
                               path("fixed.json"));
  ASSERT_EQ(fixed.code, 0) << fixed.output;
  EXPECT_NE(fixed.output.find("repair patch:"), std::string::npos) << fixed.output;
  const json j = read(path("fixed.json"));
  EXPECT_EQ(j["repairs"]["patch"]["isolated_vertices_removed"], 1) << j["repairs"].dump();
  // The repaired patch is the demo patch: the same result as from it.
  const auto clean = run_blend("-q transfer" + inputs() + " --out " + path("clean-out.ply"));
  ASSERT_EQ(clean.code, 0) << clean.output;
  EXPECT_EQ(blend::io::read_mesh(path("fixed-out.ply")).n_vertices(),
            blend::io::read_mesh(path("clean-out.ply")).n_vertices());
  // The same flag on blend fit.
  const auto fit = run_blend("fit --patch " + path("messy.obj") + " --base " +
                             path("demo/base.ply") + " --repair --out " + path("fit.ply"));
  EXPECT_EQ(fit.code, 0) << fit.output;
}

TEST_F(CliTransferApi, CompareAndDemoHonourStrict) {
  std::ofstream(path("tight-cmp.json")) << R"({"quality": {"max_feature_share": 0.001}})";
  const auto cmp = run_blend("compare" + inputs() + " --methods arap --options " +
                             path("tight-cmp.json") + " --strict --json " + path("cmp-strict.json"));
  EXPECT_EQ(cmp.code, 7) << cmp.output;
  EXPECT_NE(cmp.output.find("quality gate feature_share failed"), std::string::npos) << cmp.output;
  EXPECT_FALSE(fs::exists(path("cmp-strict.json")));
  const auto demo = run_blend("demo --no-scratch --patch-resolution 25 --options " +
                              path("tight-cmp.json") + " --strict --out " + path("demo-strict"));
  EXPECT_EQ(demo.code, 7) << demo.output;
  EXPECT_FALSE(fs::exists(path("demo-strict/blended-bump.ply")));
}

TEST_F(CliTransferApi, SweepReportsEveryCaseAndRefusesBadOptions) {
  const std::string args = "sweep --base " + path("demo/base.ply") + " --source " +
                           path("demo/patch.ply");
  const auto r = run_blend(args + " --center whole --positions 3 --size 0.1 --report " +
                           path("sweep.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const json j = read(path("sweep.json"));
  ASSERT_EQ(j["cases"].size(), 3u);
  int ok = 0;
  for (const auto& c : j["cases"]) {
    ok += c["ok"].get<bool>() ? 1 : 0;
    EXPECT_EQ(c["ok"].get<bool>(), c["error_type"].get<std::string>().empty()) << c.dump();
  }
  EXPECT_DOUBLE_EQ(j["success_rate"].get<double>(), ok / 3.0);
  EXPECT_NE(r.output.find("success: " + std::to_string(ok) + "/3"), std::string::npos) << r.output;
  for (const std::string bad : {"--center nowhere", "--cut-radius 0", "--center 99999999"}) {
    const auto e = run_blend(args + " " + bad);
    EXPECT_EQ(e.code, 3) << bad << ": " << e.output;
    EXPECT_NE(e.output.find(bad.substr(0, bad.find(' '))), std::string::npos) << e.output;
  }
}
