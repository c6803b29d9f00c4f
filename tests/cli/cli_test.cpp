// The blend program end to end: exit codes, messages, outputs.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/test_support.h"

namespace fs = std::filesystem;

namespace {

using Result = blend::test::ProgramResult;
Result blend_run(const std::string& args) { return blend::test::run_blend(args); }

class Cli : public blend::test::TempDirTest {};

}  // namespace

TEST_F(Cli, UnknownSubcommandIsAUsageError) {
  const auto r = blend_run("frobnicate");
  EXPECT_EQ(r.code, 2) << r.output;
}

TEST_F(Cli, HelpListsTheSubcommands) {
  const auto r = blend_run("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* sub : {"info", "generate", "demo"})
    EXPECT_NE(r.output.find(sub), std::string::npos) << sub;
}

TEST_F(Cli, InfoOnAMissingFileNamesItAndExitsWithIoCode) {
  const auto r = blend_run("info " + path("nope.off"));
  EXPECT_EQ(r.code, 5) << r.output;
  EXPECT_NE(r.output.find("nope.off"), std::string::npos) << r.output;
}

TEST_F(Cli, GenerateThenInfoReportsTheTopology) {
  ASSERT_EQ(blend_run("-q generate sphere --subdivisions 2 --out " + path("s.off")).code, 0);
  const auto r = blend_run("info --json " + path("s.off"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["vertices"], 162);
  EXPECT_EQ(j["boundary_loops"], 0);
  EXPECT_EQ(j["genus"], 0);
  EXPECT_EQ(j["valid"], true);
}

TEST_F(Cli, InfoReportsNonManifoldFacesTheReaderSkipped) {
  {
    std::ofstream f(path("fin.obj"));
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n";
  }
  const auto r = blend_run("info --strict " + path("fin.obj"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("skipped"), std::string::npos) << r.output;
  // Without --strict the report is printed and the exit code is 0.
  EXPECT_EQ(blend_run("info " + path("fin.obj")).code, 0);
}

TEST_F(Cli, GeneratePatchWritesGroundTruth) {
  const auto r = blend_run("-q generate bump --resolution 21 --count 2 --out " + path("b.ply") +
                           " --truth " + path("b.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(path("b.json"));
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["feature_id"].size(), 21u * 21u);
  EXPECT_EQ(j["features"].size(), 2u);
  int on_feature = 0;
  for (const auto& id : j["feature_id"]) on_feature += id.get<int>() >= 0;
  EXPECT_GT(on_feature, 0);
  EXPECT_LT(on_feature, 21 * 21);
}

#if defined(__GLIBC__) && defined(__linux__)
TEST_F(Cli, TheHeapRunsWithTheProgramsTunablesUnlessTheUserSetsThem) {
  ASSERT_EQ(blend_run("-q generate bump --resolution 21 --count 2 --out " + path("b.ply")).code, 0);
  const auto heap_with = [&](const char* tunables) {
    const char* before = std::getenv("GLIBC_TUNABLES");
    const std::string saved = before != nullptr ? before : "";
    if (tunables != nullptr)
      setenv("GLIBC_TUNABLES", tunables, 1);
    else
      unsetenv("GLIBC_TUNABLES");
    const auto r =
        blend_run("-q segment --patch " + path("b.ply") + " -o " + path("s.ply") + " --report " +
                  path("s.json"));
    if (before != nullptr)
      setenv("GLIBC_TUNABLES", saved.c_str(), 1);
    else
      unsetenv("GLIBC_TUNABLES");
    EXPECT_EQ(r.code, 0) << r.output;
    std::ifstream in(path("s.json"));
    return nlohmann::json::parse(in).value("heap", std::string());
  };
  // Unset: the program restarts itself with huge pages and its thresholds.
  const std::string own = heap_with(nullptr);
  EXPECT_NE(own.find("glibc.malloc.hugetlb=1"), std::string::npos) << own;
  EXPECT_NE(own.find("set by the program"), std::string::npos) << own;
  // The user's tunables rule: no restart; the thresholds only when unnamed.
  const std::string huge = heap_with("glibc.malloc.hugetlb=1");
  EXPECT_NE(huge.find("the user's"), std::string::npos) << huge;
  EXPECT_NE(huge.find("mallopt"), std::string::npos) << huge;
  const std::string trim = heap_with("glibc.malloc.trim_threshold=131072");
  EXPECT_NE(trim.find("the user's"), std::string::npos) << trim;
  EXPECT_EQ(trim.find("mallopt"), std::string::npos) << trim;
  // Started through the dynamic loader, /proc/self/exe is the loader: no
  // restart (it would run the loader with the program's arguments), the
  // thresholds by mallopt.
  const std::string loader = "/lib64/ld-linux-x86-64.so.2";
  if (fs::exists(loader)) {
    const auto r = blend::test::run_shell("env -u GLIBC_TUNABLES " + loader + " " +
                                          std::string(BLEND_BINARY_DIR) +
                                          "/experiments/blend -q segment --patch " + path("b.ply") +
                                          " -o " + path("l.ply") + " --report " + path("l.json"));
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream in(path("l.json"));
    const std::string heap = nlohmann::json::parse(in).value("heap", std::string());
    EXPECT_EQ(heap.find("set by the program"), std::string::npos) << heap;
    EXPECT_NE(heap.find("mallopt"), std::string::npos) << heap;
  }
}
#endif

TEST_F(Cli, BadGeneratorOptionIsInvalidInputAndWritesNothing) {
  const auto r = blend_run("generate bump --resolution 1 --out " + path("b.ply"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("resolution"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("b.ply")));
  EXPECT_EQ(blend_run("generate bump --shape hexagon --out " + path("b.ply")).code, 3);
}

TEST_F(Cli, DemoWritesOutputsAndAManifest) {
  const auto r = blend_run("-q demo --patch-resolution 33 --out " + path("demo"));
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(path("demo/manifest.json"));
  ASSERT_TRUE(in.good());
  const auto m = nlohmann::json::parse(in);
  EXPECT_EQ(m["program"], "blend");
  EXPECT_FALSE(m["version"].get<std::string>().empty());
  ASSERT_GE(m["timings"].size(), 3u);
  for (const auto& s : m["timings"]) EXPECT_GE(s["seconds"].get<double>(), 0.0);
  for (const auto& o : m["outputs"]) {
    EXPECT_TRUE(fs::exists(o["path"].get<std::string>()));
    EXPECT_EQ(o["sha256"].get<std::string>().size(), 64u);
  }
  EXPECT_EQ(m["diagnostics"]["base"]["genus"], 0);
  EXPECT_EQ(m["diagnostics"]["patch"]["vertices"], 33 * 33);
}
