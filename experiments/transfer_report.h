#pragma once
// The report format of blend transfer (defined in cmd_transfer.cpp), shared
// with blend demo.
#include <nlohmann/json.hpp>

#include "libblend/pipeline/transfer.h"

namespace blend::cli {

nlohmann::json transfer_options_json(const TransferOptions& o);
nlohmann::json transfer_diagnostics_json(const TransferResult& r);
nlohmann::json transfer_seconds_json(const TransferResult& r);

}  // namespace blend::cli
