// JSON form of the repair options and report (see json.h). The strict
// readers are the header-only ones every options struct uses.
#include "libblend/repair/json.h"

#include "libblend/pipeline/json_detail.h"
#include "libblend/repair/repair.h"

namespace blend {

using json = nlohmann::json;

BLEND_DEFINE_ENUM(KeepComponents, {KeepComponents::All, "all"},
                  {KeepComponents::Significant, "significant"},
                  {KeepComponents::Largest, "largest"})
BLEND_DEFINE_OPTIONS(RepairOptions, merge_duplicate_points, remove_isolated_vertices,
                     split_non_manifold_vertices, remove_degenerate_faces, needle_threshold,
                     cap_angle_deg, fix_orientation, keep, keep_count, negligible_size)

void to_json(json& j, const RepairReport& r) {
  j = {{"vertices_before", r.vertices_before},
       {"faces_before", r.faces_before},
       {"vertices_after", r.vertices_after},
       {"faces_after", r.faces_after},
       {"duplicate_points_merged", r.duplicate_points_merged},
       {"isolated_vertices_removed", r.isolated_vertices_removed},
       {"duplicate_faces_removed", r.duplicate_faces_removed},
       {"degenerate_faces_removed", r.degenerate_faces_removed},
       {"degenerate_faces_left", r.degenerate_faces_left},
       {"non_manifold_edges_split", r.non_manifold_edges_split},
       {"non_manifold_vertices_split", r.non_manifold_vertices_split},
       {"vertices_added_by_splitting", r.vertices_added_by_splitting},
       {"faces_reoriented", r.faces_reoriented},
       {"components_reoriented", r.components_reoriented},
       {"faces_in_reoriented_components", r.faces_in_reoriented_components},
       {"polygons_triangulated", r.polygons_triangulated},
       {"components_before", r.components_before},
       {"components_removed", r.components_removed},
       {"faces_in_removed_components", r.faces_in_removed_components},
       {"components_after", r.components_after},
       {"valid", r.valid},
       {"problems", r.problems},
       {"changes", r.changes}};
}

}  // namespace blend
