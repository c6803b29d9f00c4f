// blend figures end to end: the registry (--list, unknown names), two cheap
// figures run twice (byte-identical CSVs, non-blank PNGs, readable meshes,
// a manifest), and the numbers they report checked against what the
// figures must show: the displaced vertex of figure 4 reaches its target and
// the deformation decays with the distance from it; the thin-plate of
// figure 3 lies on the flat support, far below the bump height.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "io/mesh_io.h"
#include "render/render.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kNames = {
    "fig03_thinplate",     "fig04_biharmonic",      "fig05_arap_vs_biharmonic",
    "fig07_segmentation",  "fig09_references",      "fig10_region",
    "fig11_uv_maps",       "fig12_fitted",          "fig13_reconstruction",
    "fig14_tilt",          "fig15_stitch",          "fig16_morph",
    "fig17_blade_bumps",   "fig18_blade_scratches", "fig19_cage_segmentation",
    "fig20_cage_blend",    "fig21_noise",           "table_results"};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Rows of a CSV without quoted fields (the figures' tables), header first.
std::vector<std::vector<std::string>> read_csv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(slurp(p));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string c;
    while (std::getline(ls, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

// quantity,value tables → map.
std::map<std::string, double> read_key_values(const fs::path& p) {
  std::map<std::string, double> m;
  const auto rows = read_csv(p);
  for (size_t i = 1; i < rows.size(); ++i)
    if (rows[i].size() == 2) m[rows[i][0]] = std::stod(rows[i][1]);
  return m;
}

class CliFigures : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs the tests of this suite in parallel.
    dir_ = fs::temp_directory_path() / ("blend-cli-figures-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const char* d : {"d1", "d2"}) {
      const auto r = blend::test::run_blend(
          "-q figures --quick --only fig03_thinplate,fig04_biharmonic --out " +
          (dir_ / d).string());
      codes_.push_back(r.code);
      outputs_.push_back(r.output);
    }
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
  static std::vector<int> codes_;
  static std::vector<std::string> outputs_;
};

fs::path CliFigures::dir_;
std::vector<int> CliFigures::codes_;
std::vector<std::string> CliFigures::outputs_;

}  // namespace

TEST(CliFiguresRegistry, ListPrintsEveryName) {
  const auto r = blend::test::run_blend("figures --list");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const auto& n : kNames) EXPECT_NE(r.output.find(n), std::string::npos) << n;
}

TEST(CliFiguresRegistry, UnknownNameIsRefusedWithTheList) {
  const fs::path out = fs::temp_directory_path() / ("blend-cli-figures-nosuch-" + std::to_string(::getpid()));
  fs::remove_all(out);
  const auto r = blend::test::run_blend("figures --out " + out.string() + " --only nosuch");
  EXPECT_TRUE(r.code == 2 || r.code == 3) << r.code << " " << r.output;
  EXPECT_NE(r.output.find("nosuch"), std::string::npos) << r.output;
  for (const auto& n : {"fig03_thinplate", "fig21_noise", "table_results"})
    EXPECT_NE(r.output.find(n), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "manifest.json"));
  fs::remove_all(out);
}

TEST(CliFiguresRegistry, MissingOutIsAnError) {
  const auto r = blend::test::run_blend("figures --only fig04_biharmonic");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
}

TEST_F(CliFigures, BothRunsSucceedAndWriteAManifest) {
  ASSERT_EQ(codes_[0], 0) << outputs_[0];
  ASSERT_EQ(codes_[1], 0) << outputs_[1];
  const auto m = nlohmann::json::parse(slurp(dir_ / "d1" / "manifest.json"));
  EXPECT_EQ(m["program"], "blend");
  EXPECT_FALSE(m["version"].get<std::string>().empty());
  EXPECT_NE(m["command_line"].get<std::string>().find("--only"), std::string::npos);
  ASSERT_EQ(m["figures"].size(), 2u);
  for (const auto& f : m["figures"]) {
    EXPECT_EQ(f["status"], "ok") << f["name"];
    EXPECT_GE(f["seconds"].get<double>(), 0.0);
    EXPECT_FALSE(f["outputs"].empty());
    for (const auto& o : f["outputs"]) EXPECT_EQ(o["sha256"].get<std::string>().size(), 64u);
  }
  EXPECT_TRUE(fs::exists(dir_ / "d1" / "timings.csv"));
}

TEST_F(CliFigures, CsvsAreByteIdenticalBetweenRuns) {
  ASSERT_EQ(codes_[0], 0) << outputs_[0];
  ASSERT_EQ(codes_[1], 0) << outputs_[1];
  int compared = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir_ / "d1")) {
    if (e.path().extension() != ".csv" || e.path().filename() == "timings.csv") continue;
    const fs::path other = dir_ / "d2" / fs::relative(e.path(), dir_ / "d1");
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_EQ(slurp(e.path()), slurp(other)) << e.path();
    ++compared;
  }
  EXPECT_GE(compared, 3);  // fig03, fig04 and its summary
}

TEST_F(CliFigures, PngsAreNotBlankAndMeshesReadBack) {
  ASSERT_EQ(codes_[0], 0) << outputs_[0];
  for (const char* name : {"fig03_thinplate", "fig04_biharmonic"}) {
    const fs::path d = dir_ / "d1" / name;
    const blend::io::Image img = blend::io::read_png(d / (std::string(name) + ".png"));
    ASSERT_GT(img.width, 100);
    long drawn = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) drawn += !(img.at(x, y) == blend::io::Rgb{255, 255, 255});
    // The panels show meshes: well over 5% of the pixels are not background.
    EXPECT_GT(drawn, img.width * img.height / 20) << name;
    int meshes = 0;
    for (const auto& e : fs::directory_iterator(d)) {
      if (e.path().extension() != ".ply") continue;
      const blend::Mesh m = blend::io::read_mesh(e.path());
      EXPECT_GT(m.n_faces(), 0u) << e.path();
      ++meshes;
    }
    EXPECT_GE(meshes, 2) << name;
  }
}

TEST_F(CliFigures, BiharmonicLiftReachesItsTargetAndDecays) {
  ASSERT_EQ(codes_[0], 0) << outputs_[0];
  const auto s = read_key_values(dir_ / "d1" / "fig04_biharmonic" / "summary.csv");
  ASSERT_GT(s.at("target_dz"), 0.0);
  EXPECT_NEAR(s.at("centre_dz"), s.at("target_dz"), 1e-12);
  const auto rows = read_csv(dir_ / "d1" / "fig04_biharmonic" / "fig04_biharmonic.csv");
  ASSERT_GE(rows.size(), 5u);
  ASSERT_EQ(rows[0][3], "mean_dz");
  // Ring 0 is the lifted vertex, the last ring the held boundary; the mean
  // lift strictly decreases from ring to ring and stays within [0, target].
  EXPECT_NEAR(std::stod(rows[1][3]), s.at("target_dz"), 1e-12);
  EXPECT_NEAR(std::stod(rows.back()[3]), 0.0, 1e-12);
  for (size_t i = 2; i < rows.size(); ++i) {
    EXPECT_LT(std::stod(rows[i][3]), std::stod(rows[i - 1][3])) << "ring " << rows[i][0];
    EXPECT_GE(std::stod(rows[i][4]), -1e-9) << "ring " << rows[i][0];
    EXPECT_LE(std::stod(rows[i][5]), s.at("target_dz")) << "ring " << rows[i][0];
  }
  // A vertical lift of a flat disk: the biharmonic field has no tangential part.
  EXPECT_LT(s.at("max_abs_tangential_displacement"), 1e-9);
}

TEST_F(CliFigures, ThinPlateLiesOnTheFlatSupport) {
  ASSERT_EQ(codes_[0], 0) << outputs_[0];
  const auto k = read_key_values(dir_ / "d1" / "fig03_thinplate" / "fig03_thinplate.csv");
  const double a = k.at("bump_amplitude");
  ASSERT_GT(a, 0.0);
  // The patch does carry bumps of (nearly) their amplitude ...
  EXPECT_GT(k.at("patch_max_height"), 0.8 * a);
  // ... the one smoothing step only lowers them ...
  EXPECT_LT(k.at("smoothed_max_height"), k.at("patch_max_height"));
  // ... and the thin-plate removes them: it stays within 10% of the bump
  // height of the flat support.
  EXPECT_LT(k.at("thinplate_max_distance_to_support"), 0.1 * a);
  EXPECT_GT(k.at("feature_components"), 0.0);
}
