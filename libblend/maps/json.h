#pragma once
// JSON form of the displacement-map options and results (nlohmann::json ADL
// serializers; conventions of libblend/pipeline/json.h). Results are
// to_json only and carry no per-texel or per-vertex arrays.
#include <nlohmann/json_fwd.hpp>

namespace blend {

struct DisplacementMap;
struct MakeMapOptions;
struct MakeMapResult;
struct ApplyMapOptions;
struct ApplyMapDiagnostics;
struct ApplyMapResult;
enum class DisplacementMode;

void to_json(nlohmann::json& j, const DisplacementMode& value);
void from_json(const nlohmann::json& j, DisplacementMode& value);
void to_json(nlohmann::json& j, const MakeMapOptions& value);
void from_json(const nlohmann::json& j, MakeMapOptions& value);
void to_json(nlohmann::json& j, const ApplyMapOptions& value);
void from_json(const nlohmann::json& j, ApplyMapOptions& value);
/// The map's size, placement and metadata (no texels).
void to_json(nlohmann::json& j, const DisplacementMap& value);
void to_json(nlohmann::json& j, const MakeMapResult& value);
void to_json(nlohmann::json& j, const ApplyMapDiagnostics& value);
void to_json(nlohmann::json& j, const ApplyMapResult& value);

}  // namespace blend
