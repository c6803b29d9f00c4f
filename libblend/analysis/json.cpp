#include "libblend/analysis/json.h"

#include <nlohmann/json.hpp>

#include "libblend/analysis/metrics.h"
#include "libblend/analysis/quality.h"
#include "libblend/core/validate.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/json_detail.h"

namespace blend {

using json = nlohmann::json;

BLEND_DEFINE_OPTIONS(QualityOptions, self_intersections, degenerate_tolerance)
BLEND_DEFINE_OPTIONS(DistortionOptions, base_neighbours)
BLEND_DEFINE_OPTIONS(ValidationOptions, degenerate_area_ratio, max_examples)

void to_json(json& j, const ValidationReport& r) {
  j = {{"vertices", r.vertices},
       {"faces", r.faces},
       {"edges", r.edges},
       {"boundary_loops", r.boundary_loops},
       {"connected_components", r.components},
       {"euler_characteristic", r.euler_characteristic},
       {"genus", r.genus >= 0 ? json(r.genus) : json(nullptr)},
       {"manifold", r.manifold()},
       {"valid", r.ok()},
       {"non_triangle_faces", r.non_triangle_faces},
       {"invalid_faces", r.invalid_faces},
       {"non_manifold_edges", r.non_manifold_edges},
       {"inconsistent_edges", r.inconsistent_edges},
       {"non_manifold_vertices", r.non_manifold_vertices},
       {"degenerate_faces", r.degenerate_faces},
       {"non_finite_vertices", r.non_finite_vertices},
       {"isolated_vertices", r.isolated_vertices},
       {"problems", r.problems()}};
}

void to_json(json& j, const QualityReport& r) {
  j = {{"vertices", r.vertices},
       {"faces", r.faces},
       {"min_angle_deg", r.min_angle_deg},
       {"mean_angle_deg", r.mean_angle_deg},
       {"share_below_10deg", r.share_below_10deg},
       {"share_above_150deg", r.share_above_150deg},
       {"aspect_ratio",
        {{"p50", r.aspect_p50}, {"p90", r.aspect_p90}, {"p99", r.aspect_p99}, {"max", r.aspect_max}}},
       {"degenerate_faces", r.degenerate_faces},
       {"flipped_faces", r.flipped_faces},
       {"non_manifold_edges", r.non_manifold_edges},
       {"non_manifold_vertices", r.non_manifold_vertices},
       {"isolated_vertices", r.isolated_vertices},
       {"boundary_loops", r.boundary_loops},
       {"components", r.components},
       {"euler_characteristic", r.euler_characteristic},
       {"genus", r.genus >= 0 ? json(r.genus) : json(nullptr)},
       {"self_intersections", r.self_intersections >= 0 ? json(r.self_intersections) : json(nullptr)},
       {"closed", r.closed()},
       {"manifold", r.manifold()}};
}

void to_json(json& j, const SurfaceDistance& d) {
  j = {{"hausdorff", d.hausdorff}, {"rms", d.rms}, {"mean", d.mean}, {"samples", d.samples}};
}

void to_json(json& j, const DistortionMetrics& m) {
  json comps = json::array();
  for (std::size_t c = 0; c < m.components.size(); ++c) {
    const auto& k = m.components[c];
    comps.push_back({{"id", c},
                     {"vertices", k.vertices},
                     {"height", k.height},
                     {"diameter", k.diameter},
                     {"shape_rms", k.shape_rms},
                     {"shape_max", k.shape_max},
                     {"apex", k.apex},
                     {"foot", k.foot},
                     {"tilt_before_deg", k.tilt_before},
                     {"tilt_after_deg", k.tilt_after},
                     {"tilt_change_deg", k.tilt_change},
                     {"has_axis", k.has_axis},
                     {"rigid_residual", k.rigid_residual}});
  }
  j = {{"components", comps},
       {"shape_rms", m.shape_rms},
       {"shape_max", m.shape_max},
       {"tilt_change_max_deg", m.tilt_change_max},
       {"tilt_change_mean_deg", m.tilt_change_mean},
       {"tilt_components", m.tilt_components},
       {"rigid_residual_max", m.rigid_residual_max},
       {"rigid_residual_mean", m.rigid_residual_mean},
       {"stretch",
        {{"quantiles", {0.0, 0.05, 0.5, 0.95, 1.0}},
         {"edge_ratio", m.stretch.edge_ratio},
         {"area_ratio", m.stretch.area_ratio},
         {"flipped_faces", m.stretch.flipped_faces},
         {"degenerate_faces", m.stretch.degenerate_faces}}}};
  if (m.base.measured)
    j["base_distance"] = {{"rms", m.base.rms},
                          {"max", m.base.max},
                          {"rms_relative", m.base.rms_relative},
                          {"max_relative", m.base.max_relative}};
  j = finite_json(j);
}

}  // namespace blend
