#pragma once
// The report sections of blend transfer (cmd_transfer.cpp), shared with
// blend demo and compare: {"diagnostics": the TransferResult's JSON form
// without its timings, "seconds": its per-stage timings}.
#include <nlohmann/json.hpp>

#include "libblend/pipeline/transfer.h"

namespace blend::cli {

nlohmann::json transfer_report(const TransferResult& r);

/// Writes the patch coloured by feature / smooth (PLY: with the score R).
void write_segmentation(const Mesh& patch, const SegmentResult& seg,
                        const std::filesystem::path& out);

}  // namespace blend::cli
