#pragma once
// The pages the blend program writes with --html (report/html.h): a
// transfer, a comparison of methods on one preparation, and any meshes.
// What each page shows is decided here, so that the program and other front
// ends write the same pages.
//
//   transfer: the result P′ coloured by its per-vertex shape error
//             (docs/metrics.md) on the base; layers for the patch, its
//             segmentation coloured by the score R, the thin-plate and the
//             fitted thin-plate; a table of the report's main numbers.
//   compare:  one view per method, the results coloured on one shared
//             shape-error scale; a table with a column per method.
//   view:     the meshes given, in label colours.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "libblend/analysis/metrics.h"
#include "libblend/pipeline/transfer.h"
#include "report/html.h"

namespace blend::report {

/// `report` is the transfer's JSON report (the program's --report: keys
/// "diagnostics", "metrics", "seconds"); the tables read it. The page
/// points into the meshes, which must outlive it.
HtmlPage transfer_page(const Mesh& patch, const Mesh& base, const TransferResult& result,
                       const DistortionMetrics& metrics, const nlohmann::json& report,
                       const std::string& title);

/// One result and its metrics per method, all from one preparation;
/// `report` holds "rows", one per method in the same order (the program's
/// compare --json).
HtmlPage compare_page(const Mesh& patch, const Mesh& base, const std::vector<std::string>& methods,
                      const std::vector<TransferResult>& results,
                      const std::vector<DistortionMetrics>& metrics, const nlohmann::json& report,
                      const std::string& title);

/// Meshes with their names; the report lists their sizes.
HtmlPage view_page(const std::vector<const Mesh*>& meshes, const std::vector<std::string>& names,
                   const std::string& title);

/// The camera of a transfer page: around P′, looking along the fitted
/// thin-plate's mean normal tilted by 50° to the side, so that heights and
/// tilts show.
void frame_transfer(HtmlPage& page, const Mesh& blended, const Mesh& fitted);

/// The page's camera as a view of the software renderer (render/render.h),
/// for PNGs of the same scene; automatic framing when the page has none.
io::View page_view(const HtmlPage& page);

/// Before and after a transfer as one labelled PNG-ready image: the patch
/// over the base, and P′ on the base coloured by its shape error, from the
/// page's camera, with a colour bar.
io::Image before_after(const Mesh& patch, const Mesh& base, const TransferResult& result,
                       const DistortionMetrics& metrics, const HtmlPage& page, int panel_width = 640,
                       int panel_height = 480);

}  // namespace blend::report
