// The software renderer: framing, coverage, colour maps, occlusion,
// determinism and PNG files, checked against analytic expectations.
#include "render/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <tuple>

#include "libblend/core/errors.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using blend::InvalidInput;
using blend::IoError;
using blend::Mesh;
using namespace blend::io;

namespace {

const Rgb kWhite{255, 255, 255};

/// Plan view of the xy plane: +x right, +y up.
View top_view() {
  View v;
  v.azimuth_deg = -90;
  v.elevation_deg = 90;
  return v;
}

struct Box {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  long long count = 0;
};

/// Bounding box and count of the pixels that differ from `bg`.
Box foreground(const Image& img, Rgb bg = kWhite) {
  Box b;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (!(img.at(x, y) == bg)) {
        b.x0 = std::min(b.x0, x), b.x1 = std::max(b.x1, x);
        b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
        ++b.count;
      }
  return b;
}

long long count_color(const Image& img, Rgb c) {
  long long n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) n += img.at(x, y) == c;
  return n;
}

int channel_distance(Rgb a, Rgb b) {
  return std::max({std::abs(a.r - b.r), std::abs(a.g - b.g), std::abs(a.b - b.b)});
}

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

/// Square [x0,x0+s]×[y0,y0+s] at height z, normals +z.
Mesh square(double x0, double y0, double s, double z, int n = 2) {
  Mesh m = blend::test::grid(n, n, s, s);
  for (auto v : m.vertices()) m.point(v) += Mesh::Point(x0, y0, z);
  return m;
}

class RenderFiles : public blend::test::TempDirTest {};

}  // namespace

TEST(Render, IcosphereIsNotBlankFramedAndCentred) {
  const Mesh sphere = blend::test::icosphere(3);
  RenderOptions o;
  o.width = 160;
  o.height = 100;
  const Image img = render({{.mesh = &sphere}}, o);
  ASSERT_EQ(img.width, 160);
  ASSERT_EQ(img.height, 100);
  ASSERT_EQ(img.rgb.size(), 160u * 100u * 3u);
  const Box b = foreground(img);
  // A disc of diameter 90 px (the height minus 2 × 5 % margin): ~6360 px.
  const double disc = M_PI * 45 * 45;
  EXPECT_GT(b.count, 0.9 * disc);
  EXPECT_LT(b.count, 1.05 * disc);
  // Inside the image on all sides.
  EXPECT_GT(b.x0, 0);
  EXPECT_GT(b.y0, 0);
  EXPECT_LT(b.x1, img.width - 1);
  EXPECT_LT(b.y1, img.height - 1);
  // Height is the limiting axis: the object reaches the 5 px margin band.
  EXPECT_GE(b.y0, 4);
  EXPECT_LE(b.y0, 6);
  EXPECT_GE(b.y1, img.height - 7);
  EXPECT_LE(b.y1, img.height - 5);
  // Centred.
  EXPECT_NEAR((b.x0 + b.x1) / 2.0, (img.width - 1) / 2.0, 1.0);
  EXPECT_NEAR((b.y0 + b.y1) / 2.0, (img.height - 1) / 2.0, 1.0);
  // Shaded: the centre (facing the headlight) is brighter than the rim.
  const Rgb centre = img.at(80, 50);
  EXPECT_GT(centre.r, 170);
  EXPECT_LT(img.at(b.x0 + 1, 50).r, centre.r);
}

TEST(Render, PerspectiveIcosphereIsFramedAndCentred) {
  const Mesh sphere = blend::test::icosphere(3);
  RenderOptions o;
  o.width = 100;
  o.height = 100;
  o.view.perspective = true;
  const Box b = foreground(render({{.mesh = &sphere}}, o));
  EXPECT_GT(b.x0, 0);
  EXPECT_GT(b.y0, 0);
  EXPECT_LT(b.x1, 99);
  EXPECT_LT(b.y1, 99);
  // The projected vertices span the inner 90 px.
  EXPECT_NEAR(b.x1 - b.x0 + 1, 90, 3);
  EXPECT_NEAR(b.y1 - b.y0 + 1, 90, 3);
  EXPECT_NEAR((b.x0 + b.x1) / 2.0, 49.5, 1.0);
  EXPECT_NEAR((b.y0 + b.y1) / 2.0, 49.5, 1.0);
}

TEST_F(RenderFiles, RendersAndPngFilesAreIdenticalAcrossRuns) {
  const Mesh sphere = blend::test::icosphere(2);
  std::vector<double> s(sphere.n_vertices());
  for (auto v : sphere.vertices()) s[v.idx()] = sphere.point(v)[2];
  RenderOptions o;
  o.width = 96;
  o.height = 64;
  o.colorbar = true;
  const std::vector<RenderItem> items = {{.mesh = &sphere, .scalar = s, .wireframe = true}};
  const Image a = render(items, o);
  const Image b = render(items, o);
  EXPECT_TRUE(a == b);
  write_png(a, dir_ / "a.png");
  write_png(b, dir_ / "b.png");
  const std::string fa = file_bytes(dir_ / "a.png"), fb = file_bytes(dir_ / "b.png");
  ASSERT_GT(fa.size(), 8u);
  EXPECT_EQ(fa.substr(1, 3), "PNG");
  EXPECT_EQ(fa, fb);
}

TEST_F(RenderFiles, PngRoundTripIsExact) {
  Image img;
  img.width = 37;  // odd width: rows are not a multiple of 4 bytes
  img.height = 19;
  img.rgb.resize(37 * 19 * 3);
  for (std::size_t k = 0; k < img.rgb.size(); ++k)
    img.rgb[k] = static_cast<std::uint8_t>((k * 7919 + k / 3) % 256);
  write_png(img, dir_ / "x.png");
  const Image back = read_png(dir_ / "x.png");
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 19);
  EXPECT_TRUE(back == img);
  // Atomic write: no temporaries left behind.
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 1);
}

TEST(Render, PlanViewOfUnitSquareFillsTheExpectedFraction) {
  const Mesh sq = blend::test::grid(8, 8);
  for (auto [w, h] : {std::pair{100, 100}, std::pair{160, 100}, std::pair{100, 160}}) {
    RenderOptions o;
    o.width = w;
    o.height = h;
    o.supersample = 1;
    o.view = top_view();
    const Box b = foreground(render({{.mesh = &sq}}, o));
    // The smaller side minus 2 × 5 %: a 90 × 90 px square (pixel centres inside).
    const int side = std::min(w, h) * 9 / 10;
    EXPECT_NEAR(static_cast<double>(b.count) / (w * h), double(side * side) / (w * h), 0.005)
        << w << "x" << h;
    EXPECT_EQ(b.x1 - b.x0 + 1, side);
    EXPECT_EQ(b.y1 - b.y0 + 1, side);
  }
  // Manual framing: 2 world units across 90 px, centred on the square's
  // centre → the square covers 45 × 45 px.
  RenderOptions o;
  o.width = o.height = 100;
  o.supersample = 1;
  o.view = top_view();
  o.view.automatic_framing = false;
  o.view.center = Eigen::Vector3d(0.5, 0.5, 0);
  o.view.extent = 2.0;
  const Box b = foreground(render({{.mesh = &sq}}, o));
  EXPECT_NEAR(b.count, 45 * 45, 2 * 45 + 1);
  EXPECT_NEAR((b.x0 + b.x1) / 2.0, 49.5, 0.6);
  EXPECT_NEAR((b.y0 + b.y1) / 2.0, 49.5, 0.6);
}

TEST(Render, FineGridHasNoCracksAndFlatLightingIsExact) {
  const Mesh sq = blend::test::grid(37, 29);
  RenderOptions o;
  o.width = o.height = 64;
  o.supersample = 1;
  o.view = top_view();
  RenderItem item{.mesh = &sq, .color = {200, 100, 50}};
  const Image img = render({item}, o);
  const Box b = foreground(img);
  // Every pixel of the covered rectangle has the face colour (lit head-on).
  EXPECT_EQ(b.count, static_cast<long long>(b.x1 - b.x0 + 1) * (b.y1 - b.y0 + 1));
  EXPECT_EQ(count_color(img, {200, 100, 50}), b.count);
}

TEST(Render, ViewConventionPutsPlusXRightAndPlusYUpInPlanView) {
  const Mesh big = square(0, 0, 1, 0);
  const Mesh marker = square(0.8, 0.0, 0.2, 0.1);  // near (+x, -y) corner, above the plane
  RenderOptions o;
  o.width = o.height = 60;
  o.supersample = 1;
  o.view = top_view();
  const Rgb blue{0, 0, 255};
  const Image img = render({{.mesh = &big}, {.mesh = &marker, .color = blue}}, o);
  // The marker is in the bottom-right corner region.
  EXPECT_GT(count_color(img, blue), 50);
  EXPECT_EQ(img.at(50, 50), blue);  // bottom right
  EXPECT_FALSE(img.at(9, 9) == blue);
  // Side view from +x (az = 0, el = 0): +y right, +z up. A marker at +y is on
  // the right; one at +z at the top.
  // Small spheres as markers.
  const Mesh sphere = blend::test::icosphere(2);
  Mesh at_y = sphere, at_z = sphere;
  for (auto v : at_y.vertices()) at_y.point(v) = at_y.point(v) * 0.1 + Mesh::Point(0, 1, 0);
  for (auto v : at_z.vertices()) at_z.point(v) = at_z.point(v) * 0.1 + Mesh::Point(0, 0, 1);
  RenderOptions s;
  s.width = s.height = 80;
  s.supersample = 1;
  s.view.azimuth_deg = 0;
  s.view.elevation_deg = 0;
  const Rgb red{255, 0, 0};
  const Image side = render(
      {{.mesh = &sphere}, {.mesh = &at_y, .color = blue}, {.mesh = &at_z, .color = red}}, s);
  // Pure colours are only reached head-on: look for the brightest marker pixels.
  auto centroid = [&](auto pred) {
    double sx = 0, sy = 0;
    int n = 0;
    for (int y = 0; y < side.height; ++y)
      for (int x = 0; x < side.width; ++x)
        if (pred(side.at(x, y))) sx += x, sy += y, ++n;
    return std::tuple{n, sx / std::max(n, 1), sy / std::max(n, 1)};
  };
  const auto [nb, bx, by] = centroid([](Rgb c) { return c.b > 120 && c.r < 40 && c.g < 40; });
  const auto [nr, rx, ry] = centroid([](Rgb c) { return c.r > 120 && c.g < 40 && c.b < 40; });
  ASSERT_GT(nb, 5);
  ASSERT_GT(nr, 5);
  EXPECT_GT(bx, 60);              // +y marker on the right
  EXPECT_NEAR(by, 40, 8);         // at mid height
  EXPECT_LT(ry, 20);              // +z marker at the top
  EXPECT_NEAR(rx, 40, 8);
}

TEST(Render, OcclusionFollowsDepth) {
  const Mesh big = square(0, 0, 1, 0);
  const Mesh front = square(0.4, 0.4, 0.2, 0.1);
  const Mesh back = square(0.4, 0.4, 0.2, -0.1);
  const Rgb red{220, 0, 0}, blue{0, 0, 220};
  for (bool perspective : {false, true}) {
    RenderOptions o;
    o.width = o.height = 100;
    o.supersample = 1;
    o.view = top_view();
    o.view.perspective = perspective;
    // Draw order must not matter: the small square first and last.
    for (bool small_first : {false, true}) {
      auto scene = [&](const Mesh& small) {
        std::vector<RenderItem> items = {{.mesh = &big, .color = red},
                                         {.mesh = &small, .color = blue}};
        if (small_first) std::swap(items[0], items[1]);
        return render(items, o);
      };
      const Image in_front = scene(front);
      const Image behind = scene(back);
      // Orthographic: 0.2 / 1 of the 90 px square → ~18 × 18 px visible.
      const long long visible = count_color(in_front, blue);
      // Perspective: the unit square still spans the 90 px; the small one,
      // nearer to the eye by 0.1 of ~3.07, is a little larger (~18.6 px).
      EXPECT_GT(visible, 17 * 17) << perspective;
      EXPECT_LT(visible, perspective ? 20 * 20 : 19 * 19) << perspective;
      EXPECT_EQ(in_front.at(50, 50), blue);
      EXPECT_EQ(count_color(behind, blue), 0) << perspective;
      EXPECT_EQ(behind.at(50, 50), red);
    }
  }
}

TEST(Render, ScalarRampFollowsTheColourMapAlongX) {
  const Mesh strip = blend::test::grid(40, 4, 1.0, 0.2);
  std::vector<double> s(strip.n_vertices());
  for (auto v : strip.vertices()) s[v.idx()] = 10 + 5 * strip.point(v)[0];  // 10 .. 15
  for (const std::string map : {"viridis", "magma", "gray", "coolwarm"}) {
    RenderOptions o;
    o.width = 200;
    o.height = 40;
    o.supersample = 1;
    o.view = top_view();
    o.colormap = map;
    const Image img = render({{.mesh = &strip, .scalar = s}}, o);
    const Box b = foreground(img, o.background);
    ASSERT_GT(b.x1 - b.x0, 150) << map;
    const int y = (b.y0 + b.y1) / 2;
    // Left end ≈ colormap(0), right end ≈ colormap(1) (pixel centres lie
    // half a pixel inside, i.e. t ≈ 0.003).
    EXPECT_LE(channel_distance(img.at(b.x0, y), colormap(map, 0.0)), 4) << map;
    EXPECT_LE(channel_distance(img.at(b.x1, y), colormap(map, 1.0)), 4) << map;
    // Every pixel matches the colour map at its x position, so the colours
    // appear in the colour map's order.
    for (int x = b.x0; x <= b.x1; ++x) {
      const double t = (x + 0.5 - b.x0) / (b.x1 - b.x0 + 1);
      EXPECT_LE(channel_distance(img.at(x, y), colormap(map, t)), 4) << map << " x=" << x;
    }
  }
  // An explicit range: values above it saturate at colormap(1).
  RenderOptions o;
  o.width = 100;
  o.height = 30;
  o.supersample = 1;
  o.view = top_view();
  o.scalar_min = 0;
  o.scalar_max = 5;
  const Image sat = render({{.mesh = &strip, .scalar = s}}, o);
  EXPECT_EQ(sat.at(50, 15), colormap("viridis", 1.0));
}

TEST(Render, NanScalarsAreGreyAndColorsHavePrecedence) {
  const Mesh sq = blend::test::grid(1, 1);  // two triangles: (0,1,3) and (0,3,2)
  RenderOptions o;
  o.width = o.height = 40;
  o.supersample = 1;
  o.view = top_view();
  const std::vector<double> nan(4, std::nan(""));
  EXPECT_EQ(render({{.mesh = &sq, .scalar = nan}}, o).at(20, 20), (Rgb{128, 128, 128}));
  // Face colours: the lower-right triangle (0,1,3) is below the diagonal.
  const Rgb red{255, 0, 0}, blue{0, 0, 255};
  const Image f = render({{.mesh = &sq, .face_colors = {red, blue}}}, o);
  EXPECT_EQ(f.at(30, 30), red);   // x large, y small (bottom right)
  EXPECT_EQ(f.at(9, 9), blue);    // x small, y large (top left)
  // Constant vertex colours interpolate to themselves and win over face colours.
  const Rgb green{0, 200, 0};
  const Image v = render({{.mesh = &sq, .vertex_colors = std::vector<Rgb>(4, green),
                           .face_colors = {red, blue}}},
                         o);
  EXPECT_EQ(count_color(v, green), foreground(v).count);
}

TEST(Render, WireframeAddsDarkPixelsOnTheEdges) {
  const Mesh sq = blend::test::grid(4, 4);
  RenderOptions o;
  o.width = o.height = 100;
  o.view = top_view();
  // Faces lit head-on are 190; anti-aliasing against white only brightens.
  auto dark = [](const Image& img) {
    long long n = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) n += img.at(x, y).r < 150;
    return n;
  };
  const Image plain = render({{.mesh = &sq}}, o);
  const Image wire = render({{.mesh = &sq, .wireframe = true}}, o);
  EXPECT_EQ(dark(plain), 0);
  // 5 + 5 grid lines of 90 px and 16 diagonals (intersections overlap).
  EXPECT_GT(dark(wire), 8 * 90);
  // The grid line x = 0.5 runs through the image centre (pixels 49 | 50), at
  // y = 0.3 (row 68); the point (0.3, 0.45) is >= 4.5 px from every edge.
  int darkest = 255;
  for (int x = 48; x <= 51; ++x) darkest = std::min<int>(darkest, wire.at(x, 68).r);
  EXPECT_LT(darkest, 150);
  EXPECT_GE(plain.at(49, 68).r, 190);
  EXPECT_GE(wire.at(32, 54).r, 190);
}

TEST(Render, ColourBarShowsTheMapBottomToTop) {
  const Mesh sq = blend::test::grid(2, 2);
  std::vector<double> s(sq.n_vertices());
  for (auto v : sq.vertices()) s[v.idx()] = sq.point(v)[0];
  RenderOptions o;
  o.width = 200;
  o.height = 100;
  o.view = top_view();
  o.colorbar = true;
  const Image img = render({{.mesh = &sq, .scalar = s}}, o);
  // The bar sits at the right edge, vertically from 15 to 85.
  const int x = img.width - 4 - 2;
  EXPECT_LE(channel_distance(img.at(x, 84), colormap("viridis", 0.0)), 6);
  EXPECT_LE(channel_distance(img.at(x, 15), colormap("viridis", 1.0)), 6);
  EXPECT_LE(channel_distance(img.at(x, 50), colormap("viridis", 0.5)), 6);
  // Without a scalar there is no bar.
  const Image none = render({{.mesh = &sq}}, o);
  EXPECT_EQ(none.at(x, 50), kWhite);
}

TEST(Render, LargeImagesRenderInBandsWithoutSeams) {
  // 2000 × 1200 samples exceed one band: the square must still be solid.
  const Mesh sq = blend::test::grid(3, 3);
  RenderOptions o;
  o.width = 2000;
  o.height = 1200;
  o.supersample = 1;
  o.view = top_view();
  const Image img = render({{.mesh = &sq, .color = {10, 20, 30}}}, o);
  const Box b = foreground(img);
  EXPECT_EQ(b.y1 - b.y0 + 1, 1080);
  EXPECT_EQ(b.x1 - b.x0 + 1, 1080);
  EXPECT_EQ(b.count, 1080LL * 1080);
  EXPECT_EQ(count_color(img, {10, 20, 30}), b.count);
}

TEST(Render, SupersamplingAntiAliasesEdges) {
  const Mesh sphere = blend::test::icosphere(2);
  RenderOptions o;
  o.width = o.height = 48;
  o.supersample = 4;
  RenderItem item{.mesh = &sphere, .color = {0, 0, 0}};
  const Image img = render({item}, o);
  // Black object on white: silhouette pixels are partial greys.
  long long partial = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Rgb c = img.at(x, y);
      partial += c.r > 20 && c.r < 235;
    }
  EXPECT_GT(partial, 40);
}

TEST(Colormap, EndpointsAreThePublishedValuesAndTIsClamped) {
  EXPECT_EQ(colormap("viridis", 0.0), (Rgb{68, 1, 84}));      // #440154
  EXPECT_EQ(colormap("viridis", 1.0), (Rgb{253, 231, 37}));   // #fde725
  EXPECT_EQ(colormap("viridis", 0.5), (Rgb{33, 145, 140}));   // #21918c
  EXPECT_EQ(colormap("magma", 0.0), (Rgb{0, 0, 4}));          // #000004
  EXPECT_EQ(colormap("magma", 1.0), (Rgb{252, 253, 191}));    // #fcfdbf
  EXPECT_EQ(colormap("gray", 0.5), (Rgb{128, 128, 128}));
  EXPECT_EQ(colormap("viridis", -3.0), colormap("viridis", 0.0));
  EXPECT_EQ(colormap("viridis", 7.0), colormap("viridis", 1.0));
  // coolwarm: blue → light grey → red.
  const Rgb lo = colormap("coolwarm", 0), mid = colormap("coolwarm", 0.5),
            hi = colormap("coolwarm", 1);
  EXPECT_GT(lo.b, lo.r);
  EXPECT_GT(hi.r, hi.b);
  EXPECT_EQ(mid.r, mid.g);
  // Viridis brightens monotonically (sum of channels as a proxy).
  int prev = -1;
  for (int k = 0; k <= 50; ++k) {
    const Rgb c = colormap("viridis", k / 50.0);
    const int sum = 299 * c.r + 587 * c.g + 114 * c.b;
    EXPECT_GE(sum, prev) << k;
    prev = sum;
  }
  EXPECT_THROW(colormap("jet", 0.5), InvalidInput);
}

TEST(Colormap, LabelColoursAreDistinctAndDeterministic) {
  std::vector<int> labels;
  for (int l = -1; l < 24; ++l) labels.push_back(l);
  const auto c = label_colors(labels);
  ASSERT_EQ(c.size(), labels.size());
  EXPECT_EQ(c[0], (Rgb{160, 160, 160}));
  std::set<std::tuple<int, int, int>> seen;
  for (const Rgb& x : c) seen.insert({x.r, x.g, x.b});
  EXPECT_EQ(seen.size(), c.size());
  // The colour of a label does not depend on its position or neighbours.
  const auto d = label_colors({5, 3, 5});
  EXPECT_EQ(d[0], c[6]);
  EXPECT_EQ(d[1], c[4]);
  EXPECT_EQ(d[2], d[0]);
  EXPECT_THROW(label_colors({0, -2}), InvalidInput);
}

TEST(Hconcat, PanelsAreSideBySideAndTopAligned) {
  Image a{.width = 2, .height = 3, .rgb = std::vector<std::uint8_t>(2 * 3 * 3, 10)};
  Image b{.width = 3, .height = 1, .rgb = std::vector<std::uint8_t>(3 * 1 * 3, 20)};
  const Image c = hconcat({a, b}, {1, 2, 3});
  EXPECT_EQ(c.width, 5);
  EXPECT_EQ(c.height, 3);
  EXPECT_EQ(c.at(1, 2), (Rgb{10, 10, 10}));
  EXPECT_EQ(c.at(2, 0), (Rgb{20, 20, 20}));
  EXPECT_EQ(c.at(4, 0), (Rgb{20, 20, 20}));
  EXPECT_EQ(c.at(3, 1), (Rgb{1, 2, 3}));
  EXPECT_THROW(hconcat({}), InvalidInput);
  EXPECT_THROW(hconcat({a, Image{}}), InvalidInput);
  EXPECT_THROW((void)c.at(5, 0), InvalidInput);
}

TEST(Render, BadInputIsRejected) {
  const Mesh sq = blend::test::grid(2, 2);
  RenderOptions small;
  small.width = small.height = 32;
  EXPECT_THROW(render({}, small), InvalidInput);
  EXPECT_THROW(render({{.mesh = nullptr}}, small), InvalidInput);
  EXPECT_THROW(render({{.mesh = &sq, .scalar = {1.0, 2.0}}}, small), InvalidInput);
  EXPECT_THROW(render({{.mesh = &sq, .vertex_colors = std::vector<Rgb>(3)}}, small), InvalidInput);
  EXPECT_THROW(render({{.mesh = &sq, .face_colors = std::vector<Rgb>(7)}}, small), InvalidInput);
  Mesh bad = sq;
  bad.point(Mesh::VertexHandle(4))[1] = std::nan("");
  EXPECT_THROW(render({{.mesh = &bad}}, small), InvalidInput);
  Mesh inf = sq;
  inf.point(Mesh::VertexHandle(0))[0] = INFINITY;
  EXPECT_THROW(render({{.mesh = &inf}}, small), InvalidInput);
  Mesh points_only;
  points_only.add_vertex({0, 0, 0});
  EXPECT_THROW(render({{.mesh = &points_only}}, small), InvalidInput);
  for (auto [w, h] : {std::pair{15, 32}, std::pair{32, 15}, std::pair{16385, 32}, std::pair{0, -1}}) {
    RenderOptions o = small;
    o.width = w;
    o.height = h;
    EXPECT_THROW(render({{.mesh = &sq}}, o), InvalidInput) << w << "x" << h;
  }
  RenderOptions o = small;
  o.colormap = "rainbow";
  EXPECT_THROW(render({{.mesh = &sq}}, o), InvalidInput);
  o = small;
  o.supersample = 0;
  EXPECT_THROW(render({{.mesh = &sq}}, o), InvalidInput);
  o = small;
  o.scalar_min = 2, o.scalar_max = 1;
  EXPECT_THROW(render({{.mesh = &sq}}, o), InvalidInput);
  o = small;
  o.view.automatic_framing = false;
  o.view.extent = 0;
  EXPECT_THROW(render({{.mesh = &sq}}, o), InvalidInput);
  o = small;
  o.view.azimuth_deg = std::nan("");
  EXPECT_THROW(render({{.mesh = &sq}}, o), InvalidInput);
  o = small;
  o.view.margin = 0.5;
  EXPECT_THROW(render({{.mesh = &sq}}, o), InvalidInput);
  // Minimum and maximum sizes are accepted.
  o = small;
  o.width = o.height = 16;
  EXPECT_EQ(render({{.mesh = &sq}}, o).rgb.size(), 16u * 16u * 3u);
}

TEST_F(RenderFiles, PngErrorsAreIoErrorsAndLeaveNothingBehind) {
  EXPECT_THROW(read_png(dir_ / "missing.png"), IoError);
  {
    std::ofstream(dir_ / "text.png") << "not a png\n";
  }
  EXPECT_THROW(read_png(dir_ / "text.png"), IoError);
  Image img{.width = 16, .height = 16, .rgb = std::vector<std::uint8_t>(16 * 16 * 3, 7)};
  EXPECT_THROW(write_png(img, dir_ / "no-such-dir" / "x.png"), IoError);
  EXPECT_FALSE(fs::exists(dir_ / "no-such-dir"));
  Image broken = img;
  broken.rgb.pop_back();
  EXPECT_THROW(write_png(broken, dir_ / "b.png"), InvalidInput);
  EXPECT_FALSE(fs::exists(dir_ / "b.png"));
  // An existing target is replaced only by a complete file.
  write_png(img, dir_ / "ok.png");
  EXPECT_THROW(write_png(broken, dir_ / "ok.png"), InvalidInput);
  EXPECT_TRUE(read_png(dir_ / "ok.png") == img);
}
