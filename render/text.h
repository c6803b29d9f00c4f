#pragma once
// Text on images: labels, captions and colour-bar numbers drawn with a real
// font (DejaVu Sans from Debian's fonts-dejavu-core, rasterized by
// stb_truetype from libstb-dev; $BLEND_FONT_DIR names another folder). Deterministic: the same text, size and
// position give the same bytes.
#include <string>

#include "render/render.h"

namespace blend::io {

enum class TextAlign { Left, Center, Right };

struct TextStyle {
  double size = 16.0;  ///< pixel height of the font's em
  Rgb color{20, 20, 20};
  bool bold = false;
  TextAlign align = TextAlign::Left;
};

/// Draws UTF-8 `text` (one line) with its baseline at y; x is its left end,
/// centre or right end by `style.align`. Pixels outside the image are
/// clipped. Throws IoError when the font file is missing (install
/// fonts-dejavu-core).
void draw_text(Image& image, int x, int y, const std::string& text, const TextStyle& style = {});

/// Width of `text` in pixels at style.size.
int text_width(const std::string& text, const TextStyle& style = {});

/// `panel` with a title strip above (bold) and, when `caption` is not
/// empty, a caption strip below (e.g. the metric the panel shows).
Image labelled(const Image& panel, const std::string& title, const std::string& caption = "",
               Rgb background = {255, 255, 255});

/// A horizontal colour bar of `colormap` over [min, max] with its two end
/// values and `label`, `width` pixels wide: to place under a panel whose
/// colours encode a number.
Image colorbar_strip(const std::string& colormap, double min, double max, const std::string& label,
                     int width, Rgb background = {255, 255, 255});

}  // namespace blend::io
