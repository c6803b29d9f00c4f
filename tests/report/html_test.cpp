// The HTML page writer: the embedded report, the tables' cells, the size cap
// and its decimation, and the errors. (The page in a browser:
// tests/report/test_browser.py.)
#include "report/html.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <regex>

#include "libblend/core/errors.h"
#include "libblend/synth/synth.h"
#include "tests/test_support.h"

using namespace blend;
using nlohmann::json;

namespace {

class Html : public test::TempDirTest {};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The text of <script id="ID" type="application/json">…</script>.
std::string script(const std::string& page, const std::string& id) {
  const std::string open = "<script id=\"" + id + "\" type=\"application/json\">";
  const auto a = page.find(open);
  const auto b = page.find("</script>", a);
  return page.substr(a + open.size(), b - a - open.size());
}

report::HtmlPage small_page(const Mesh& m) {
  report::HtmlPage page;
  page.title = "a <title> & more";
  report::HtmlLayer l;
  l.id = "mesh";
  l.name = "mesh";
  l.mesh = &m;
  page.layers.push_back(l);
  page.report = {{"metrics", {{"shape_rms", 0.125}, {"name", "x</script>y"}}}, {"rows", {1, 2}}};
  report::HtmlTable t;
  t.title = "numbers";
  t.columns = {"value"};
  t.rows = {{"rms", {"/metrics/shape_rms"}}, {"missing", {"/metrics/nothing"}},
            {"second row", {"/rows/1"}}};
  page.tables.push_back(t);
  return page;
}

}  // namespace

TEST_F(Html, EmbedsTheReportAndItsValuesInTheTable) {
  const Mesh m = synth::plane({.nx = 5, .ny = 5});
  const auto r = report::write_html(small_page(m), path("p.html"));
  const std::string page = slurp(path("p.html"));
  EXPECT_EQ(r.bytes, (long long)page.size());
  EXPECT_EQ(json::parse(script(page, "blend-report"))["metrics"]["name"], "x</script>y");
  EXPECT_NE(page.find("data-pointer=\"/metrics/shape_rms\" data-value=\"0.125\">0.125<"), std::string::npos);
  EXPECT_NE(page.find("data-pointer=\"/metrics/nothing\" data-value=\"null\">-<"), std::string::npos);
  EXPECT_NE(page.find("data-value=\"2\">2<"), std::string::npos);
  EXPECT_NE(page.find("<title>a &lt;title&gt; &amp; more</title>"), std::string::npos);
  const json data = json::parse(script(page, "blend-data"));
  ASSERT_EQ(data["layers"].size(), 1u);
  EXPECT_EQ(data["layers"][0]["vertices"], 25);
  EXPECT_EQ(data["layers"][0]["faces"], 32);
  // three.js is inside the page: nothing is fetched when it is viewed.
  EXPECT_EQ(page.find("<script src="), std::string::npos);
  EXPECT_NE(page.find("OrbitControls"), std::string::npos);
}

TEST_F(Html, DecimatesToFitTheCap) {
  const Mesh big = synth::sphere({.subdivisions = 7});  // 327,680 faces
  report::HtmlPage page = small_page(big);
  report::HtmlOptions o;
  o.max_bytes = 4ll << 20;
  const auto r = report::write_html(page, path("big.html"), o);
  EXPECT_LE(r.bytes, o.max_bytes);
  EXPECT_EQ(r.decimated_layers, 1);
  EXPECT_LT(r.max_faces_per_layer, 250000);
  const std::string text = slurp(path("big.html"));
  const json data = json::parse(script(text, "blend-data"));
  EXPECT_EQ(data["layers"][0]["faces"], 327680);  // the source's size is kept
  EXPECT_NE(data["layers"][0]["note"].get<std::string>().find("of 327680 triangles"), std::string::npos);
  // A cap no preview fits: an error, and no file.
  o.max_bytes = 1000;
  EXPECT_THROW(report::write_html(page, path("none.html"), o), IoError);
  EXPECT_FALSE(std::filesystem::exists(path("none.html")));
}

TEST_F(Html, Errors) {
  const Mesh m = synth::plane({.nx = 3, .ny = 3});
  report::HtmlPage page = small_page(m);
  EXPECT_THROW(report::write_html(report::HtmlPage{}, path("a.html")), InvalidInput);
  page.views.push_back({"v", {"nope"}});
  EXPECT_THROW(report::write_html(page, path("a.html")), InvalidInput);
  page.views.clear();
  page.layers.push_back(page.layers[0]);
  EXPECT_THROW(report::write_html(page, path("a.html")), InvalidInput);  // id repeats
  page.layers.pop_back();
  page.layers[0].vertex_colors.assign(2, io::Rgb{1, 2, 3});
  EXPECT_THROW(report::write_html(page, path("a.html")), InvalidInput);
  page.layers[0].vertex_colors.clear();
  report::HtmlOptions o;
  o.three_dir = dir_ / "no-three";
  EXPECT_THROW(report::write_html(page, path("a.html"), o), IoError);
  EXPECT_FALSE(std::filesystem::exists(path("a.html")));
}

TEST(HtmlColors, ScalarColorsSpanTheRange) {
  double lo = std::nan(""), hi = std::nan("");
  const auto c = report::scalar_colors({2.0, 4.0, std::nan(""), 3.0}, "gray", lo, hi);
  EXPECT_EQ(lo, 2.0);
  EXPECT_EQ(hi, 4.0);
  EXPECT_EQ(c[0], io::colormap("gray", 0.0));
  EXPECT_EQ(c[1], io::colormap("gray", 1.0));
  EXPECT_EQ(c[3], io::colormap("gray", 0.5));
  EXPECT_EQ(c[2], (io::Rgb{175, 180, 195}));  // NaN: neutral grey
}
