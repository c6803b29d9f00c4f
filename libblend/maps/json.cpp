// JSON form of the displacement-map options and results (see json.h).
#include "libblend/maps/json.h"

#include "libblend/maps/displacement.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/json_detail.h"

namespace blend {

using json = nlohmann::json;

BLEND_DEFINE_ENUM(DisplacementMode, {DisplacementMode::Vector, "vector"},
                  {DisplacementMode::Height, "height"})
BLEND_DEFINE_OPTIONS(MakeMapOptions, resolution, padding, anchor, reference, uv_to_world, source,
                     software)
BLEND_DEFINE_OPTIONS(ApplyMapOptions, at_vertex, rotate_deg, scale, height_scale, mode,
                     mask_threshold, reference, region_margin, parameterization, refine_edge,
                     refine_tolerance, max_added_vertices)

void to_json(json& j, const DisplacementMap& m) {
  j = {{"width", m.width},
       {"height", m.height},
       {"uv_min", m.uv_min},
       {"uv_max", m.uv_max},
       {"origin", m.origin},
       {"uv_to_world", m.uv_to_world},
       {"texel_size", m.width > 0 ? m.texel_size() : 0.0},
       {"frame", m.frame},
       {"source", m.source},
       {"software", m.software}};
}

void to_json(json& j, const MakeMapResult& r) {
  j = {{"map", r.map},
       {"anchor", r.anchor},
       {"resolution", r.resolution},
       {"covered_texels", r.covered_texels},
       {"masked_texels", r.masked_texels},
       {"max_displacement", r.max_displacement},
       {"rotation_deg", r.rotation_deg},
       {"seconds", r.seconds}};
  j = finite_json(j);
}

void to_json(json& j, const ApplyMapDiagnostics& d) {
  j = {{"region_vertices", d.region_vertices},
       {"region_faces", d.region_faces},
       {"displaced_vertices", d.displaced_vertices},
       {"vertices_added", d.vertices_added},
       {"faces_added", d.faces_added},
       {"deviation_max", d.deviation_max},
       {"deviation_rms", d.deviation_rms},
       {"deviation_max_relative", d.deviation_max_relative},
       {"map_height", d.map_height},
       {"uncovered_texels", d.uncovered_texels},
       {"masked_texels", d.masked_texels},
       {"region_radius", d.region_radius},
       {"max_displacement", d.max_displacement},
       {"rotation_deg", d.rotation_deg},
       {"parameterization", d.parameterization},
       {"distortion", d.distortion},
       {"seconds_region", d.seconds_region},
       {"seconds_parameterize", d.seconds_parameterize},
       {"seconds_sample", d.seconds_sample},
       {"seconds_total", d.seconds_total}};
  j = finite_json(j);
}

void to_json(json& j, const ApplyMapResult& r) {
  j = {{"vertices", r.mesh.n_vertices()},
       {"faces", r.mesh.n_faces()},
       {"warnings", r.warnings},
       {"diagnostics", r.diagnostics}};
}

}  // namespace blend
