#pragma once
// JSON form of the quality report (defined in cmd_quality.cpp), shared with
// the other subcommands that report mesh quality.
#include <nlohmann/json.hpp>

#include "libblend/analysis/quality.h"

namespace blend {

nlohmann::json to_json(const QualityReport& report);
nlohmann::json to_json(const SurfaceDistance& distance);

}  // namespace blend
