#pragma once
// JSON form of the repair options and report (nlohmann::json ADL
// serializers; conventions of libblend/pipeline/json.h: keys are the field
// names, enums lower-case strings, reading is strict and starts from the
// defaults).
#include <nlohmann/json_fwd.hpp>

namespace blend {

struct RepairOptions;
struct RepairReport;
enum class KeepComponents;

void to_json(nlohmann::json& j, const KeepComponents& value);
void from_json(const nlohmann::json& j, KeepComponents& value);
void to_json(nlohmann::json& j, const RepairOptions& value);
void from_json(const nlohmann::json& j, RepairOptions& value);
void to_json(nlohmann::json& j, const RepairReport& value);

}  // namespace blend
