#pragma once
// JSON form of the renderer's options (nlohmann::json ADL serializers;
// conventions of libblend/pipeline/json.h). A colour is [r, g, b] (0–255),
// a point [x, y, z].
#include <nlohmann/json_fwd.hpp>

namespace blend::io {

struct Rgb;
struct View;
struct RenderOptions;

void to_json(nlohmann::json& j, const Rgb& value);
void from_json(const nlohmann::json& j, Rgb& value);
void to_json(nlohmann::json& j, const View& value);
void from_json(const nlohmann::json& j, View& value);
void to_json(nlohmann::json& j, const RenderOptions& value);
void from_json(const nlohmann::json& j, RenderOptions& value);

}  // namespace blend::io
