// Text with stb_truetype (see text.h).
#include "render/text.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <mutex>
#include <vector>

#include "libblend/core/errors.h"

#define STB_TRUETYPE_IMPLEMENTATION
#define STBTT_STATIC
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#endif
#include <stb/stb_truetype.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace blend::io {

namespace {

/// $BLEND_FONT_DIR when set, else the build's BLEND_FONT_DIR.
std::string font_dir() {
  if (const char* env = std::getenv("BLEND_FONT_DIR"); env && *env) return env;
  return BLEND_FONT_DIR;
}

struct Font {
  std::vector<unsigned char> data;
  stbtt_fontinfo info{};
};

const Font& font(bool bold) {
  static std::once_flag once[2];
  static Font fonts[2];
  const int k = bold ? 1 : 0;
  std::call_once(once[k], [k] {
    const std::string path = font_dir() + (k ? "/DejaVuSans-Bold.ttf" : "/DejaVuSans.ttf");
    std::ifstream in(path, std::ios::binary);
    if (!in) return;
    fonts[k].data.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (!stbtt_InitFont(&fonts[k].info, fonts[k].data.data(), 0)) fonts[k].data.clear();
  });
  if (fonts[k].data.empty())
    throw IoError("text: cannot read the font " + font_dir() +
                  (k ? "/DejaVuSans-Bold.ttf" : "/DejaVuSans.ttf") + " (install fonts-dejavu-core)");
  return fonts[k];
}

/// UTF-8 → code points (invalid bytes become U+FFFD).
std::vector<int> codepoints(const std::string& s) {
  std::vector<int> out;
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    int n = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    if (n == 0 || i + n > s.size()) {
      out.push_back(0xFFFD);
      ++i;
      continue;
    }
    int cp = n == 1 ? c : c & (0x7F >> n);
    for (int k = 1; k < n; ++k) cp = (cp << 6) | (static_cast<unsigned char>(s[i + k]) & 0x3F);
    out.push_back(cp);
    i += std::size_t(n);
  }
  return out;
}

double advance(const Font& f, const std::vector<int>& cps, double scale) {
  double x = 0;
  for (std::size_t i = 0; i < cps.size(); ++i) {
    int adv = 0, lsb = 0;
    stbtt_GetCodepointHMetrics(&f.info, cps[i], &adv, &lsb);
    x += adv * scale;
    if (i + 1 < cps.size()) x += scale * stbtt_GetCodepointKernAdvance(&f.info, cps[i], cps[i + 1]);
  }
  return x;
}

}  // namespace

int text_width(const std::string& text, const TextStyle& style) {
  const Font& f = font(style.bold);
  const double scale = stbtt_ScaleForMappingEmToPixels(&f.info, float(style.size));
  return int(std::ceil(advance(f, codepoints(text), scale)));
}

void draw_text(Image& image, int x, int y, const std::string& text, const TextStyle& style) {
  const Font& f = font(style.bold);
  const float scale = stbtt_ScaleForMappingEmToPixels(&f.info, float(style.size));
  const auto cps = codepoints(text);
  double pen = x;
  const double width = advance(f, cps, scale);
  if (style.align == TextAlign::Center) pen -= width / 2;
  if (style.align == TextAlign::Right) pen -= width;
  std::vector<unsigned char> glyph;
  for (std::size_t i = 0; i < cps.size(); ++i) {
    const float shift = float(pen - std::floor(pen));
    int x0, y0, x1, y1;
    stbtt_GetCodepointBitmapBoxSubpixel(&f.info, cps[i], scale, scale, shift, 0, &x0, &y0, &x1, &y1);
    const int w = x1 - x0, h = y1 - y0;
    if (w > 0 && h > 0) {
      glyph.assign(std::size_t(w) * std::size_t(h), 0);
      stbtt_MakeCodepointBitmapSubpixel(&f.info, glyph.data(), w, h, w, scale, scale, shift, 0, cps[i]);
      const int gx = int(std::floor(pen)) + x0, gy = y + y0;
      for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
          const int px = gx + c, py = gy + r;
          if (px < 0 || py < 0 || px >= image.width || py >= image.height) continue;
          const int a = glyph[std::size_t(r) * std::size_t(w) + std::size_t(c)];
          if (a == 0) continue;
          std::uint8_t* p = &image.rgb[(std::size_t(py) * std::size_t(image.width) + std::size_t(px)) * 3];
          p[0] = std::uint8_t((p[0] * (255 - a) + style.color.r * a + 127) / 255);
          p[1] = std::uint8_t((p[1] * (255 - a) + style.color.g * a + 127) / 255);
          p[2] = std::uint8_t((p[2] * (255 - a) + style.color.b * a + 127) / 255);
        }
    }
    int adv = 0, lsb = 0;
    stbtt_GetCodepointHMetrics(&f.info, cps[i], &adv, &lsb);
    pen += adv * scale;
    if (i + 1 < cps.size()) pen += scale * stbtt_GetCodepointKernAdvance(&f.info, cps[i], cps[i + 1]);
  }
}

Image labelled(const Image& panel, const std::string& title, const std::string& caption,
               Rgb background) {
  const double size = std::clamp(panel.width / 24.0, 13.0, 22.0);
  const int top = title.empty() ? 0 : int(std::lround(size * 1.8));
  const int bottom = caption.empty() ? 0 : int(std::lround(size * 1.6));
  Image out;
  out.width = panel.width;
  out.height = panel.height + top + bottom;
  out.rgb.assign(std::size_t(out.width) * std::size_t(out.height) * 3, 0);
  for (std::size_t i = 0; i < out.rgb.size(); i += 3)
    out.rgb[i] = background.r, out.rgb[i + 1] = background.g, out.rgb[i + 2] = background.b;
  std::copy(panel.rgb.begin(), panel.rgb.end(),
            out.rgb.begin() + std::ptrdiff_t(std::size_t(top) * std::size_t(out.width) * 3));
  if (!title.empty())
    draw_text(out, out.width / 2, int(std::lround(size * 1.3)), title,
              {.size = size, .bold = true, .align = TextAlign::Center});
  if (!caption.empty())
    draw_text(out, out.width / 2, top + panel.height + int(std::lround(size * 1.15)), caption,
              {.size = size * 0.85, .color = {60, 60, 60}, .align = TextAlign::Center});
  return out;
}

Image colorbar_strip(const std::string& colormap_name, double min, double max,
                     const std::string& label, int width, Rgb background) {
  const double size = std::clamp(width / 40.0, 11.0, 16.0);
  Image out;
  out.width = width;
  out.height = int(std::lround(size * 4.6));
  out.rgb.assign(std::size_t(out.width) * std::size_t(out.height) * 3, 0);
  for (std::size_t i = 0; i < out.rgb.size(); i += 3)
    out.rgb[i] = background.r, out.rgb[i + 1] = background.g, out.rgb[i + 2] = background.b;
  const int x0 = width / 6, x1 = width - width / 6, y0 = int(size * 0.4), y1 = y0 + int(size);
  for (int y = y0 - 1; y <= y1; ++y)
    for (int x = x0 - 1; x <= x1; ++x) {
      if (x < 0 || y < 0 || x >= out.width || y >= out.height) continue;
      const Rgb c = (x >= x0 && x < x1 && y >= y0 && y < y1)
                        ? colormap(colormap_name, double(x - x0) / std::max(1, x1 - x0 - 1))
                        : Rgb{60, 60, 60};
      std::uint8_t* p = &out.rgb[(std::size_t(y) * std::size_t(out.width) + std::size_t(x)) * 3];
      p[0] = c.r, p[1] = c.g, p[2] = c.b;
    }
  char lo[32], hi[32];
  std::snprintf(lo, sizeof lo, "%.3g", min);
  std::snprintf(hi, sizeof hi, "%.3g", max);
  const int base = y1 + int(size * 1.3);
  const TextStyle s{.size = size, .color = {40, 40, 40}};
  draw_text(out, x0, base, lo, {.size = size, .color = s.color, .align = TextAlign::Left});
  draw_text(out, x1, base, hi, {.size = size, .color = s.color, .align = TextAlign::Right});
  draw_text(out, width / 2, base + int(size * 1.4), label,
            {.size = size, .color = s.color, .align = TextAlign::Center});
  return out;
}

}  // namespace blend::io
