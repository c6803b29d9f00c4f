#pragma once
// JSON form of the merge options and results (nlohmann::json ADL
// serializers; conventions of libblend/pipeline/json.h).
#include <nlohmann/json_fwd.hpp>

namespace blend {

struct StitchOptions;
struct MorphOptions;
struct MergeOptions;
struct MergeResult;
enum class MergeMethod;

void to_json(nlohmann::json& j, const MergeMethod& value);
void from_json(const nlohmann::json& j, MergeMethod& value);
void to_json(nlohmann::json& j, const StitchOptions& value);
void from_json(const nlohmann::json& j, StitchOptions& value);
void to_json(nlohmann::json& j, const MorphOptions& value);
void from_json(const nlohmann::json& j, MorphOptions& value);
void to_json(nlohmann::json& j, const MergeOptions& value);
void from_json(const nlohmann::json& j, MergeOptions& value);
void to_json(nlohmann::json& j, const MergeResult& value);

}  // namespace blend
