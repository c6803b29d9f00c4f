#include "experiments/fit_report.h"

#include <cmath>

namespace blend::cli {

nlohmann::json finite_json(nlohmann::json j) {
  if (j.is_number_float()) return std::isfinite(j.get<double>()) ? j : nlohmann::json(nullptr);
  if (j.is_array() || j.is_object())
    for (auto& e : j) e = finite_json(e);
  return j;
}

nlohmann::json parameterize_json(const ParameterizeResult& r) {
  const auto& p = r.report;
  const auto& d = r.distortion;
  return {{"planar_shortcut", r.planar},
          {"init", solvers::to_string(p.init_used)},
          {"iterations", p.iterations},
          {"converged", p.converged},
          {"stop", solvers::to_string(p.stop)},
          {"initial_energy", p.initial_energy},
          {"energy", p.energy},
          {"flipped", p.flipped},
          {"distortion",
           {{"area_max", d.area_max},
            {"area_mean", d.area_mean},
            {"conformal_max", d.conformal_max},
            {"conformal_mean", d.conformal_mean},
            {"angle_error_deg_max", d.angle_error_deg_max},
            {"angle_error_deg_mean", d.angle_error_deg_mean},
            {"symmetric_dirichlet", d.symmetric_dirichlet},
            {"edge_length_error_max", d.edge_length_error_max}}},
          {"seconds",
           {{"precompute", p.precompute_seconds},
            {"init", p.init_seconds},
            {"iterations", p.solve_seconds},
            {"total", r.total_seconds}}}};
}

nlohmann::json fit_json(const FitResult& r) {
  const auto& a = r.alignment;
  return finite_json(
      {{"references", {{"count", r.references.size()}, {"automatic", r.auto_references}}},
       {"patch_flipped", r.patch_flipped},
       {"region",
        {{"vertices", r.region.mesh.n_vertices()},
         {"faces", r.region.mesh.n_faces()},
         {"growths", r.region_growths},
         {"rings", r.region_rings},
         {"geodesic_radius", r.region_radius},
         {"holes_filled", r.region.holes_filled},
         {"touches_base_boundary", r.region.touches_base_boundary}}},
       {"parameterize_patch", parameterize_json(r.patch_uv)},
       {"parameterize_region", parameterize_json(r.region_uv)},
       {"alignment",
        {{"angle_deg", a.angle * 180.0 / M_PI},
         {"scale", a.scale},
         {"rms", a.rms},
         {"max_residual", a.max_residual},
         {"iterations", a.iterations},
         {"converged", a.converged},
         {"message", a.message}}},
       {"map", {{"outside", r.map.outside.size()}}},
       {"seconds",
        {{"placement", r.seconds.placement},
         {"region", r.seconds.region},
         {"parameterize_patch", r.seconds.parameterize_patch},
         {"parameterize_region", r.seconds.parameterize_region},
         {"align", r.seconds.align},
         {"map", r.seconds.map},
         {"total", r.seconds.total}}}});
}

}  // namespace blend::cli
