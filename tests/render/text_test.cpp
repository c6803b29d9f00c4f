// Text drawn with DejaVu Sans: where the ink falls, widths, determinism,
// labelled panels and colour-bar strips.
#include "render/text.h"

#include <gtest/gtest.h>

using namespace blend::io;

namespace {

Image blank(int w, int h) {
  Image im;
  im.width = w;
  im.height = h;
  im.rgb.assign(std::size_t(w) * h * 3, 255);
  return im;
}

struct Ink {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  long count = 0;
};

Ink ink(const Image& im) {
  Ink k;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      if (im.at(x, y).r < 128) {
        k.x0 = std::min(k.x0, x), k.y0 = std::min(k.y0, y);
        k.x1 = std::max(k.x1, x), k.y1 = std::max(k.y1, y);
        ++k.count;
      }
  return k;
}

}  // namespace

TEST(Text, InkSitsOnTheBaselineWithinItsWidth) {
  Image im = blank(300, 60);
  const TextStyle s{.size = 20};
  draw_text(im, 10, 40, "ARAP HEIGHT", s);
  const Ink k = ink(im);
  ASSERT_GT(k.count, 100);
  EXPECT_GE(k.x0, 10);
  EXPECT_LE(k.x1, 10 + text_width("ARAP HEIGHT", s));
  EXPECT_LE(k.y1, 41);       // nothing below the baseline: no descender here
  EXPECT_GE(k.y0, 40 - 20);  // caps within the em above it
  EXPECT_LT(k.y0, 30);
}

TEST(Text, AlignmentWidthAndDeterminism) {
  const TextStyle s{.size = 16};
  EXPECT_GT(text_width("arap and biharmonic", s), text_width("arap", s));
  EXPECT_NEAR(text_width("abc", {.size = 32}), 2 * text_width("abc", s), 2);
  Image a = blank(200, 40), b = blank(200, 40);
  draw_text(a, 100, 30, "tilt 1.8°", {.size = 16, .align = TextAlign::Center});
  draw_text(b, 100, 30, "tilt 1.8°", {.size = 16, .align = TextAlign::Center});
  EXPECT_EQ(a, b);
  const Ink k = ink(a);
  EXPECT_NEAR((k.x0 + k.x1) / 2.0, 100.0, 3.0);  // centred
  Image c = blank(50, 20);
  draw_text(c, -100, 10, "clipped off the left", s);  // no crash, nothing out of bounds
  draw_text(c, 40, 500, "below", s);
}

TEST(Text, LabelledPanelAndColorbar) {
  const Image panel = blank(320, 200);
  const Image l = labelled(panel, "ARAP", "shape error 0.002");
  EXPECT_EQ(l.width, 320);
  EXPECT_GT(l.height, 200 + 30);
  EXPECT_GT(ink(l).count, 50);
  const Image bar = colorbar_strip("viridis", 0.0, 1.5, "height", 320);
  EXPECT_EQ(bar.width, 320);
  // The bar's middle row holds the map's colours from left to right.
  const int y = int(std::lround(std::clamp(320 / 40.0, 11.0, 16.0) * 0.4)) + 3;
  EXPECT_EQ(bar.at(320 / 6, y), colormap("viridis", 0.0));
  const Image none = labelled(panel, "", "");
  EXPECT_EQ(none, panel);
}
