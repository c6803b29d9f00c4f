// blend render end to end: a generated sphere to a PNG, options, errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "io/mesh_io.h"
#include "render/render.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using blend::io::Image;
using blend::io::Rgb;

namespace {

class CliRender : public blend::test::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    blend::io::write_mesh(blend::test::icosphere(2), dir_ / "s.off");
    blend::io::write_mesh(blend::test::grid(4, 4), dir_ / "g.obj");
  }
};

long long non_white(const Image& img) {
  long long n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) n += !(img.at(x, y) == Rgb{255, 255, 255});
  return n;
}

std::string bytes(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST_F(CliRender, WritesAFramedDeterministicPng) {
  const std::string args = "-q render " + path("s.off") + " --width 64 --height 48 --out ";
  auto r = blend::test::run_blend(args + path("a.png"));
  ASSERT_EQ(r.code, 0) << r.output;
  r = blend::test::run_blend(args + path("b.png"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(bytes(path("a.png")), bytes(path("b.png")));
  const Image img = blend::io::read_png(path("a.png"));
  EXPECT_EQ(img.width, 64);
  EXPECT_EQ(img.height, 48);
  // A disc of diameter ~43 px (48 minus the margins) covers ~1450 px.
  EXPECT_GT(non_white(img), 1200);
  EXPECT_LT(non_white(img), 1700);
  EXPECT_EQ(img.at(0, 0), (Rgb{255, 255, 255}));
}

TEST_F(CliRender, ScalarFileWireframeAndPlanView) {
  // Scalar = x for the 5x5 grid vertices (row-major, x fastest).
  {
    std::ofstream s(path("x.txt"));
    s << "# x coordinate\n";
    for (int j = 0; j <= 4; ++j)
      for (int i = 0; i <= 4; ++i) s << i / 4.0 << (i == 4 ? "\n" : " ");
  }
  const auto r = blend::test::run_blend("-q render " + path("g.obj") + " --scalar " + path("x.txt") +
                                        " --colormap gray --view=-90,90 --width 40 --height 40 "
                                        "--supersample 1 --out " + path("g.png"));
  ASSERT_EQ(r.code, 0) << r.output;
  const Image img = blend::io::read_png(path("g.png"));
  // Plan view, +x to the right: black on the left, white-ish on the right.
  EXPECT_LT(img.at(3, 20).r, 20);
  EXPECT_GT(img.at(36, 20).r, 235);
  EXPECT_LT(img.at(15, 20).r, img.at(25, 20).r);

  const auto w = blend::test::run_blend("-q render " + path("g.obj") + " --wireframe --view=-90,90 "
                                        "--width 40 --height 40 --out " + path("w.png"));
  ASSERT_EQ(w.code, 0) << w.output;
  const Image wire = blend::io::read_png(path("w.png"));
  long long dark = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) dark += wire.at(x, y).r < 150;
  EXPECT_GT(dark, 100);
}

TEST_F(CliRender, SeveralMeshesInOneScene) {
  const auto r = blend::test::run_blend("-q render " + path("s.off") + " " + path("g.obj") +
                                        " --width 64 --height 64 --out " + path("two.png"));
  ASSERT_EQ(r.code, 0) << r.output;
  const Image img = blend::io::read_png(path("two.png"));
  // The second mesh gets a label colour: some pixels are clearly not grey.
  long long coloured = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const Rgb c = img.at(x, y);
      coloured += std::max({c.r, c.g, c.b}) - std::min({c.r, c.g, c.b}) > 40;
    }
  EXPECT_GT(coloured, 20);
}

TEST_F(CliRender, ErrorsHaveExitCodesAndWriteNothing) {
  // Missing mesh: file error.
  auto r = blend::test::run_blend("-q render " + path("none.off") + " --out " + path("o.png"));
  EXPECT_EQ(r.code, 5) << r.output;
  EXPECT_NE(r.output.find("none.off"), std::string::npos) << r.output;
  // Scalar count mismatch: invalid input, naming the file.
  { std::ofstream(path("short.txt")) << "1 2 3\n"; }
  r = blend::test::run_blend("-q render " + path("s.off") + " --scalar " + path("short.txt") +
                             " --out " + path("o.png"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("short.txt"), std::string::npos) << r.output;
  // A non-number in the scalar file.
  { std::ofstream(path("bad.txt")) << "1 2\nabc\n"; }
  r = blend::test::run_blend("-q render " + path("s.off") + " --scalar " + path("bad.txt") +
                             " --out " + path("o.png"));
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("line 2"), std::string::npos) << r.output;
  // Size out of range.
  r = blend::test::run_blend("-q render " + path("s.off") + " --width 8 --out " + path("o.png"));
  EXPECT_EQ(r.code, 3) << r.output;
  // Not a .png target.
  r = blend::test::run_blend("-q render " + path("s.off") + " --out " + path("o.jpg"));
  EXPECT_EQ(r.code, 3) << r.output;
  // Missing output directory.
  r = blend::test::run_blend("-q render " + path("s.off") + " --out " + path("nodir/o.png"));
  EXPECT_EQ(r.code, 5) << r.output;
  // Missing --out: usage error.
  r = blend::test::run_blend("-q render " + path("s.off"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_FALSE(fs::exists(path("o.png")));
  EXPECT_FALSE(fs::exists(path("o.jpg")));
}
