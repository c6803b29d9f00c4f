#include "libblend/merge/merge.h"

#include <nlohmann/json.hpp>

#include "libblend/analysis/json.h"
#include "libblend/merge/json.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/json_detail.h"
#include "libblend/pipeline/option_check.h"
#include "solvers/common/timer.h"

namespace blend {

using json = nlohmann::json;

void validate(const MergeOptions& o) {
  const detail::Check s{"stitch."};
  s.non_negative("band", o.stitch.band);
  s.at_least("relax_iterations", o.stitch.relax_iterations, 0);
  s.range("relax_step", o.stitch.relax_step, 0.0, 1.0, true, false);
  s.range("relax_feature_angle_deg", o.stitch.relax_feature_angle_deg, 0.0, 180.0, false, false);
  s.at_least("max_region_growths", o.stitch.max_region_growths, 0);
  detail::check(s.sub("parameterize.arap"), o.stitch.parameterize.arap);
  const detail::Check m{"morph."};
  m.non_negative("refine_edge", o.morph.refine_edge);
  m.at_least("max_added_vertices", o.morph.max_added_vertices, 0);
  m.non_negative("tolerance", o.morph.tolerance);
}

MergeResult merge(const Mesh& base, const TransferResult& transfer, const MergeOptions& options) {
  validate(options);
  const Timer t0;
  MergeResult r;
  r.method = options.method;
  r.patch_mean_edge = refine_edge_for(transfer);
  if (options.method == MergeMethod::Stitch) {
    StitchResult s = stitch(base, transfer, options.stitch);
    r.mesh = std::move(s.mesh);
    s.mesh = Mesh();
    r.warnings = s.warnings;
    r.stitch = std::move(s);
  } else {
    MorphOptions mo = options.morph;
    if (options.refine_to_patch) mo.refine_edge = r.patch_mean_edge;
    r.refine_edge = mo.refine_edge;
    MorphResult m = morph(base, transfer, mo);
    if (options.measure) r.deviation = morph_deviation(base, transfer, m);
    r.mesh = std::move(m.mesh);
    m.mesh = Mesh();
    r.warnings = m.warnings;
    r.morph = std::move(m);
  }
  if (options.measure) r.quality = mesh_quality(r.mesh);
  r.seconds = t0.seconds();
  return r;
}

BLEND_DEFINE_ENUM(MergeMethod, {MergeMethod::Stitch, "stitch"}, {MergeMethod::Morph, "morph"})
BLEND_DEFINE_OPTIONS(StitchOptions, band, relax_iterations, relax_step, relax_feature_angle_deg,
                     max_region_growths, parameterize)
BLEND_DEFINE_OPTIONS(MorphOptions, refine_edge, max_added_vertices, tolerance)
BLEND_DEFINE_OPTIONS(MergeOptions, method, stitch, morph, refine_to_patch, measure)

void to_json(json& j, const MergeResult& r) {
  j = {{"method", r.method},
       {"vertices", r.mesh.n_vertices()},
       {"faces", r.mesh.n_faces()},
       {"patch_mean_edge", r.patch_mean_edge},
       {"warnings", r.warnings},
       {"seconds", r.seconds}};
  if (r.stitch) {
    const StitchResult& s = *r.stitch;
    j["base_faces_removed"] = s.base_faces_removed;
    j["gap_triangles"] = s.gap_triangles;
    j["region_growths"] = s.region_growths;
    j["hole_boundary_vertices"] = s.hole_boundary_vertices;
    j["patch_boundary_vertices"] = s.patch_boundary_vertices;
  }
  if (r.morph) {
    const MorphResult& m = *r.morph;
    j["refine_edge"] = r.refine_edge;
    j["moved_vertices"] = m.moved.size();
    j["vertices_added"] = m.vertices_added;
    j["faces_added"] = m.faces_added;
    j["footprint_faces"] = m.footprint_faces;
    j["folded_faces"] = m.flipped_faces;
    j["max_footprint_edge"] = m.max_footprint_edge;
    j["seconds_refine"] = m.seconds_refine;
    j["seconds_morph"] = m.seconds_morph;
  }
  if (r.deviation) {
    const MorphDeviation& d = *r.deviation;
    j["deviation"] = {{"hausdorff", d.hausdorff},
                      {"patch_to_mesh", d.patch_to_mesh},
                      {"mesh_to_patch", d.mesh_to_patch},
                      {"rms", d.rms},
                      {"feature_height", d.feature_height},
                      {"hausdorff_over_feature_height", d.relative()}};
  }
  if (r.quality) j["quality"] = *r.quality;
  j = finite_json(j);
}

}  // namespace blend
