#pragma once
// JSON form of the analysis results (nlohmann::json ADL serializers, to_json
// only; conventions of libblend/pipeline/json.h).
#include <nlohmann/json_fwd.hpp>

namespace blend {

struct QualityReport;
struct SurfaceDistance;
struct DistortionMetrics;

void to_json(nlohmann::json& j, const QualityReport& report);
void to_json(nlohmann::json& j, const SurfaceDistance& distance);
void to_json(nlohmann::json& j, const DistortionMetrics& metrics);

}  // namespace blend
