#pragma once
// JSON form of the analysis options and results, and of the validation
// report of libblend/core/validate.h (nlohmann::json ADL serializers;
// conventions of libblend/pipeline/json.h; results are to_json only).
#include <nlohmann/json_fwd.hpp>

namespace blend {

struct QualityOptions;
struct QualityReport;
struct SurfaceDistance;
struct DistortionOptions;
struct DistortionMetrics;
struct ValidationOptions;
struct ValidationReport;

void to_json(nlohmann::json& j, const QualityOptions& options);
void from_json(const nlohmann::json& j, QualityOptions& options);
void to_json(nlohmann::json& j, const DistortionOptions& options);
void from_json(const nlohmann::json& j, DistortionOptions& options);
void to_json(nlohmann::json& j, const ValidationOptions& options);
void from_json(const nlohmann::json& j, ValidationOptions& options);
/// Counts, topology, `manifold`, `valid` (ok()) and the problems' messages.
void to_json(nlohmann::json& j, const ValidationReport& report);

void to_json(nlohmann::json& j, const QualityReport& report);
void to_json(nlohmann::json& j, const SurfaceDistance& distance);
void to_json(nlohmann::json& j, const DistortionMetrics& metrics);

}  // namespace blend
