// JSON form of the renderer's options (see json.h).
#include "render/json.h"

#include "libblend/pipeline/json_detail.h"
#include "render/render.h"

namespace blend::io {

using json = nlohmann::json;

void to_json(json& j, const Rgb& c) { j = {c.r, c.g, c.b}; }

void from_json(const json& j, Rgb& c) {
  const auto bad = [&] {
    return InvalidOption("", "expected [r, g, b] with integers in [0, 255], got " + j.dump());
  };
  if (!j.is_array() || j.size() != 3) throw bad();
  int v[3];
  for (std::size_t i = 0; i < 3; ++i) {
    if (!j[i].is_number_integer() || j[i].get<long long>() < 0 || j[i].get<long long>() > 255)
      throw bad();
    v[i] = j[i].get<int>();
  }
  c = {std::uint8_t(v[0]), std::uint8_t(v[1]), std::uint8_t(v[2])};
}

BLEND_DEFINE_OPTIONS(View, azimuth_deg, elevation_deg, automatic_framing, margin, center, extent,
                     perspective)
BLEND_DEFINE_OPTIONS(RenderOptions, width, height, supersample, view, colormap, scalar_min,
                     scalar_max, background, colorbar)

}  // namespace blend::io
