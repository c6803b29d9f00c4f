#include "libblend/pipeline/json.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "libblend/pipeline/json_detail.h"
#include "libblend/pipeline/transfer.h"

namespace blend {

using json = nlohmann::json;

namespace solvers {

BLEND_DEFINE_ENUM(ArapEnergy, {ArapEnergy::SpokesAndRims, "spokes-and-rims"},
                  {ArapEnergy::Spokes, "spokes"})
BLEND_DEFINE_ENUM(MassKind, {MassKind::Barycentric, "barycentric"}, {MassKind::Voronoi, "voronoi"})
BLEND_DEFINE_ENUM(ArapInit, {ArapInit::tutte, "tutte"}, {ArapInit::harmonic, "harmonic"},
                  {ArapInit::lscm, "lscm"}, {ArapInit::plane, "plane"})
BLEND_DEFINE_ENUM(ParamEnergy, {ParamEnergy::arap, "arap"},
                  {ParamEnergy::symmetric_dirichlet, "symmetric-dirichlet"},
                  {ParamEnergy::arap_barrier, "arap-barrier"})
BLEND_DEFINE_ENUM(ArapStop, {ArapStop::relative_change, "relative_change"},
                  {ArapStop::energy_tolerance, "energy_tolerance"},
                  {ArapStop::max_iterations, "max_iterations"}, {ArapStop::stalled, "stalled"},
                  {ArapStop::blocked, "blocked"})
BLEND_DEFINE_ENUM(AlignModel, {AlignModel::rigid, "rigid"}, {AlignModel::scale, "scale"},
                  {AlignModel::stretch, "stretch"}, {AlignModel::warp, "warp"})
BLEND_DEFINE_ENUM(AlignLoss, {AlignLoss::squared, "squared"}, {AlignLoss::huber, "huber"},
                  {AlignLoss::cauchy, "cauchy"})

BLEND_DEFINE_OPTIONS(LinearSolverOptions, tolerance, max_iterations, refinement_threshold,
                     max_refinement_steps, many_solves, num_threads)
BLEND_DEFINE_OPTIONS(CotanOptions, max_cot, degenerate_area_ratio)
BLEND_DEFINE_OPTIONS(ArapOptions, energy, tolerance, max_iterations, anderson, num_threads,
                     backend, linear_solver, cotan)
BLEND_DEFINE_OPTIONS(BiharmonicOptions, mass, backend, linear_solver, cotan, refinement_threshold,
                     max_refinement_steps)
BLEND_DEFINE_OPTIONS(ArapParamOptions, init, energy, max_iterations, relative_tolerance,
                     energy_tolerance, step_fraction, threads, backend, solver_options,
                     line_search, record_history, anderson, barrier_weight, barrier_area)

// AlignOptions by hand: its warp box is an Eigen box, written as
// {"min": [u, v], "max": [u, v]}, or null when empty (the sources' box).
void to_json(json& j, const AlignOptions& v) {
  j = json::object();
  j["model"] = v.model;
  j["stretch_weight"] = v.stretch_weight;
  j["loss"] = v.loss;
  j["loss_scale"] = v.loss_scale;
  j["warp_cells"] = v.warp_cells;
  if (v.warp_box.isEmpty())
    j["warp_box"] = nullptr;
  else
    j["warp_box"] = {{"min", {v.warp_box.min().x(), v.warp_box.min().y()}},
                     {"max", {v.warp_box.max().x(), v.warp_box.max().y()}}};
  j["collinear_tolerance"] = v.collinear_tolerance;
  j["max_iterations"] = v.max_iterations;
  j["init_from_procrustes"] = v.init_from_procrustes;
}

void from_json(const json& j, AlignOptions& v) {
  static const char* const keys[] = {"model",      "stretch_weight",      "loss",
                                     "loss_scale", "warp_cells",          "warp_box",
                                     "collinear_tolerance", "max_iterations", "init_from_procrustes"};
  json_detail::check_object(j, keys);
  json_detail::read(j, "model", v.model);
  json_detail::read(j, "stretch_weight", v.stretch_weight);
  json_detail::read(j, "loss", v.loss);
  json_detail::read(j, "loss_scale", v.loss_scale);
  json_detail::read(j, "warp_cells", v.warp_cells);
  if (const auto it = j.find("warp_box"); it != j.end()) {
    if (it->is_null()) {
      v.warp_box.setEmpty();
    } else {
      std::array<double, 2> lo{}, hi{};
      try {
        lo = it->at("min").get<std::array<double, 2>>();
        hi = it->at("max").get<std::array<double, 2>>();
      } catch (const json::exception&) {
        throw InvalidOption("warp_box", "expected null or {\"min\": [u, v], \"max\": [u, v]}, got " +
                                            it->dump());
      }
      v.warp_box = Eigen::AlignedBox2d(Eigen::Vector2d(lo[0], lo[1]), Eigen::Vector2d(hi[0], hi[1]));
    }
  }
  json_detail::read(j, "collinear_tolerance", v.collinear_tolerance);
  json_detail::read(j, "max_iterations", v.max_iterations);
  json_detail::read(j, "init_from_procrustes", v.init_from_procrustes);
}

void to_json(json& j, const SolveReport& v) {
  j = {{"converged", v.converged},
       {"iterations", v.iterations},
       {"relative_residual", v.relative_residual},
       {"refinement_steps", v.refinement_steps}};
}

void to_json(json& j, const ArapParamReport& p) {
  j = {{"init_requested", p.init_requested},
       {"init_used", p.init_used},
       {"init_flipped", p.init_flipped},
       {"iterations", p.iterations},
       {"converged", p.converged},
       {"stop", p.stop},
       {"initial_energy", p.initial_energy},
       {"energy", p.energy},
       {"relative_change", p.relative_change},
       {"flipped", p.flipped},
       {"limited_steps", p.limited_steps},
       {"min_step", p.min_step},
       {"last_solve", p.last_solve},
       {"anderson_accepted", p.anderson_accepted},
       {"seconds_precompute", p.precompute_seconds},
       {"seconds_init", p.init_seconds},
       {"seconds_solve", p.solve_seconds}};
}

void to_json(json& j, const UvDistortion& d) {
  j = {{"triangles", d.triangles},
       {"area_max", d.area_max},
       {"area_mean", d.area_mean},
       {"conformal_max", d.conformal_max},
       {"conformal_mean", d.conformal_mean},
       {"angle_error_deg_max", d.angle_error_deg_max},
       {"angle_error_deg_mean", d.angle_error_deg_mean},
       {"symmetric_dirichlet", d.symmetric_dirichlet},
       {"edge_length_error_max", d.edge_length_error_max},
       {"area_ratio", d.area_ratio}};
}

void to_json(json& j, const AlignResult& a) {
  j = {{"angle_deg", a.angle * 180.0 / M_PI},
       {"scale", a.scale},
       {"stretch", {{a.stretch(0, 0), a.stretch(0, 1)}, {a.stretch(1, 0), a.stretch(1, 1)}}},
       {"rms", a.rms},
       {"max_residual", a.max_residual},
       {"spread", {{"rms", a.spread.rms}, {"aspect", a.spread.aspect}}},
       {"initial_cost", a.initial_cost},
       {"final_cost", a.final_cost},
       {"iterations", a.iterations},
       {"converged", a.converged},
       {"message", a.message},
       {"seconds", a.seconds}};
}

}  // namespace solvers

BLEND_DEFINE_ENUM(SplitMethod, {SplitMethod::paper, "paper"}, {SplitMethod::height, "height"},
                  {SplitMethod::whole, "whole"})
BLEND_DEFINE_ENUM(ScoreCombination, {ScoreCombination::Max, "max"}, {ScoreCombination::Mean, "mean"})
BLEND_DEFINE_ENUM(RotationMeasure, {RotationMeasure::FaceMin, "face-min"},
                  {RotationMeasure::VertexNormals, "vertex-normals"})
BLEND_DEFINE_ENUM(ThinPlateMethod, {ThinPlateMethod::Biharmonic, "biharmonic"},
                  {ThinPlateMethod::Split, "split"})
BLEND_DEFINE_ENUM(MassType, {MassType::Barycentric, "barycentric"}, {MassType::Voronoi, "voronoi"})
BLEND_DEFINE_ENUM(ReferenceStrategy, {ReferenceStrategy::spread, "spread"},
                  {ReferenceStrategy::closest, "closest"})
BLEND_DEFINE_ENUM(RegionMethod, {RegionMethod::Rings, "rings"}, {RegionMethod::Geodesic, "geodesic"})
BLEND_DEFINE_ENUM(AlignMethod, {AlignMethod::Procrustes, "procrustes"}, {AlignMethod::Ceres, "ceres"})
BLEND_DEFINE_ENUM(LatticePriority, {LatticePriority::EdgeLength, "edge-length"},
                  {LatticePriority::Quadric, "quadric"})
BLEND_DEFINE_ENUM(BoundaryBlend, {BoundaryBlend::Off, "off"}, {BoundaryBlend::Auto, "auto"},
                  {BoundaryBlend::On, "on"})
BLEND_DEFINE_ENUM(ArapInitialGuess, {ArapInitialGuess::Biharmonic, "biharmonic"},
                  {ArapInitialGuess::Fitted, "fitted"}, {ArapInitialGuess::Rest, "rest"},
                  {ArapInitialGuess::Detail, "detail"})

BLEND_DEFINE_OPTIONS(SegmentOptions, lambda, threshold, combine, rotation, percentile,
                     min_scale_fraction, min_component_size, erode, dilate, split, refine_fraction,
                     capture_fraction, capture_rings, refine_rings, refine_growth, wall_angle_deg, fill_holes, force_boundary_smooth,
                     fix_boundary, require_disk, solver, smoothing_max_iterations, refine_solver,
                     num_threads)
BLEND_DEFINE_OPTIONS(ThinPlateOptions, method, mass, solver, tolerance, multigrid_direct_size,
                     refinement_threshold, max_refinement_steps, max_residual, num_threads)
BLEND_DEFINE_OPTIONS(AutoReferenceOptions, k, strategy, band, max_distance)
BLEND_DEFINE_OPTIONS(RegionOptions, method, rings, radius, seed_radius)
BLEND_DEFINE_OPTIONS(ParameterizeOptions, arap, what, planar_tolerance)
BLEND_DEFINE_OPTIONS(MapOptions, tolerance)
BLEND_DEFINE_OPTIONS(FitOptions, auto_references, region, geodesic_margin, footprint_region,
                     footprint_margin, max_growths, grow_factor, project_outside, parameterize,
                     patch_init, patch_energy_tolerance,
                     align_method, align, map)
BLEND_DEFINE_OPTIONS(LatticeOptions, priority, ratio, min_vertices, keep_boundary,
                     max_normal_deviation_deg, min_aspect_ratio, arap, snap_smooth, snap_solver,
                     locate_tolerance)
BLEND_DEFINE_OPTIONS(ReconstructOptions, method, solver, num_threads, arap, arap_initial_guess,
                     biharmonic, lattice, parameters, blend, blend_width,
                     tail_anchor_fraction)
BLEND_DEFINE_OPTIONS(QualityGateOptions, enabled, max_facing_away, max_feature_share,
                     max_feature_boundary, max_area_distortion, max_angle_distortion, max_flips,
                     max_mapped_stretch)
BLEND_DEFINE_OPTIONS(TransferOptions, segment, thin_plate, fit, reconstruct, quality, solver,
                     num_threads)

// ---- results -------------------------------------------------------------------

void to_json(json& j, const SegmentDiagnostics& d) {
  const auto& q = d.score_quantiles;
  j = {{"mean_edge_length", d.mean_edge_length},
       {"time_step", d.time_step},
       {"scale_displacement", d.scale_displacement},
       {"scale_rotation", d.scale_rotation},
       {"score_quantiles",
        {{"min", q[0]}, {"median", q[1]}, {"q90", q[2]}, {"q99", q[3]}, {"max", q[4]}}},
       {"above_threshold", d.above_threshold},
       {"dropped_small", d.dropped_small},
       {"removed_erosion", d.removed_erosion},
       {"added_dilation", d.added_dilation},
       {"added_fill", d.added_fill},
       {"removed_boundary", d.removed_boundary},
       {"refined", d.refined},
       {"refine_region", d.refine_region},
       {"refine_factorizations", d.refine_factorizations},
       {"refine_rings_max", d.refine_rings_max},
       {"refine_added", d.refine_added},
       {"refine_removed", d.refine_removed},
       {"capture_passes", d.capture_passes},
       {"capture_added", d.capture_added},
       {"refine_wall_feet", d.refine_wall_feet},
       {"refine_solve_residual", d.refine_solve_residual},
       {"mesh_components", d.mesh_components},
       {"boundary_loops", d.boundary_loops},
       {"smoothing_solve", d.smoothing_solve},
       {"seconds_smoothing", d.seconds_smoothing},
       {"seconds_scores", d.seconds_scores},
       {"seconds_cleanup", d.seconds_cleanup},
       {"seconds_refine", d.seconds_refine},
       {"seconds_total", d.seconds_total}};
}

// The counts and components, then the diagnostics' fields at the same level.
void to_json(json& j, const SegmentResult& r) {
  json comps = json::array();
  for (std::size_t c = 0; c < r.components.size(); ++c) {
    const auto& k = r.components[c];
    comps.push_back({{"id", c},
                     {"vertices", k.vertices.size()},
                     {"first_vertex", k.vertices.empty() ? -1 : k.vertices.front()},
                     {"touches_boundary", k.touches_boundary},
                     {"max_score", k.max_score}});
  }
  j = r.diagnostics;
  j["feature_vertices"] = r.feature.size();
  j["smooth_vertices"] = r.smooth.size();
  j["component_count"] = r.components.size();
  j["components"] = comps;
  j["warnings"] = r.warnings;
}

void to_json(json& j, const ThinPlateDiagnostics& d) {
  j = {{"free_vertices", d.free_vertices},
       {"fixed_vertices", d.fixed_vertices},
       {"system_nonzeros", d.system_nonzeros},
       {"relative_residual", d.relative_residual},
       {"refinement_steps", d.refinement_steps},
       {"iterations", d.iterations},
       {"converged", d.converged},
       {"max_displacement", d.max_displacement},
       {"seconds_build", d.seconds_build},
       {"seconds_factor", d.seconds_factor},
       {"seconds_solve", d.seconds_solve},
       {"seconds_total", d.seconds_total}};
}

void to_json(json& j, const ThinPlateResult& r) {
  j = r.diagnostics;
  j["vertices"] = r.mesh.n_vertices();
  j["warnings"] = r.warnings;
}

void to_json(json& j, const ParameterizeResult& r) {
  j = r.report;
  j["planar_shortcut"] = r.planar;
  j["distortion"] = r.distortion;
  j["seconds_total"] = r.total_seconds;
}

void to_json(json& j, const FitTimings& s) {
  j = {{"placement", s.placement},
       {"region", s.region},
       {"parameterize_patch", s.parameterize_patch},
       {"parameterize_region", s.parameterize_region},
       {"align", s.align},
       {"map", s.map},
       {"total", s.total}};
}

void to_json(json& j, const FitResult& r) {
  j = {{"references",
        {{"count", r.references.size()},
         {"automatic", r.auto_references},
         {"spread_rms", r.reference_spread.rms},
         {"spread_aspect", r.reference_spread.aspect}}},
       {"patch_flipped", r.patch_flipped},
       {"region",
        {{"vertices", r.region.mesh.n_vertices()},
         {"faces", r.region.mesh.n_faces()},
         {"growths", r.region_growths},
         {"shrinks", r.region_shrinks},
         {"rings", r.region_rings},
         {"geodesic_radius", r.region_radius},
         {"holes_filled", r.region.holes_filled},
         {"bowties_fixed", r.region.bowties_fixed},
         {"touches_base_boundary", r.region.touches_base_boundary}}},
       {"parameterize_patch", r.patch_uv},
       {"parameterize_region", r.region_uv},
       {"alignment", r.alignment},
       {"map", {{"outside", r.map.outside.size()}, {"projected", r.projected_outside}}},
       {"warnings", r.warnings},
       {"seconds", r.seconds}};
}

void to_json(json& j, const BlendReport& b) {
  j = {{"applied", b.applied},
       {"reason", b.reason},
       {"width", b.width},
       {"band_vertices", b.band_vertices},
       {"faded_components", b.faded_components},
       {"max_removed", b.max_removed}};
}

void to_json(json& j, const ReconstructResult& r) {
  j = {{"method", r.method},
       {"iterations", r.iterations},
       {"converged", r.converged},
       {"energy_initial", r.energy.empty() ? 0.0 : r.energy.front()},
       {"energy_final", r.energy.empty() ? 0.0 : r.energy.back()},
       {"energy", r.energy.size() <= 1000 ? json(r.energy) : json()},
       {"relative_residual", r.relative_residual},
       {"flipped_faces", r.flipped_faces},
       {"flipped_smooth_faces", r.flipped_smooth_faces},
       {"max_detail_over_diagonal", r.max_detail},
       {"metrics", r.metrics},
       {"blend", r.blend},
       {"warnings", r.warnings},
       {"seconds_precompute", r.seconds_precompute},
       {"seconds_solve", r.seconds_solve},
       {"seconds_blend", r.seconds_blend},
       {"seconds_total", r.seconds_total}};
}

void to_json(json& j, const TransferTimings& s) {
  j = {{"validate", s.validate},   {"segment", s.segment},         {"thin_plate", s.thin_plate},
       {"fit", s.fit},             {"reconstruct", s.reconstruct}, {"reconstruct_prepare", s.reconstruct_prepare},
       {"prepare", s.prepare},     {"total", s.total},             {"fit_stages", s.fit_stages}};
}

void to_json(json& j, const GateResult& g) {
  j = {{"name", g.name},           {"stage", g.stage},   {"value", g.value},
       {"threshold", g.threshold}, {"passed", g.passed}, {"message", g.message}};
}

void to_json(json& j, const TransferResult& r) {
  j = finite_json({{"patch", {{"vertices", r.blended.n_vertices()}, {"faces", r.blended.n_faces()}}},
                   {"segmentation", r.segmentation},
                   {"thin_plate", r.thin_plate},
                   {"fit", r.fit},
                   {"reconstruct", r.reconstruction},
                   {"warnings", r.warnings},
                   {"gates", r.gates},
                   {"seconds", r.seconds}});
}

json finite_json(json j) {
  if (j.is_number_float()) return std::isfinite(j.get<double>()) ? j : json(nullptr);
  if (j.is_array() || j.is_object())
    for (auto& e : j) e = finite_json(e);
  return j;
}

json without_timings(json j) {
  if (j.is_object()) {
    json out = json::object();
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string& k = it.key();
      const bool timing = k == "seconds" || k.rfind("seconds_", 0) == 0 ||
                          (k.size() > 8 && k.compare(k.size() - 8, 8, "_seconds") == 0);
      if (!timing) out[k] = without_timings(it.value());
    }
    return out;
  }
  if (j.is_array())
    for (auto& e : j) e = without_timings(e);
  return j;
}

}  // namespace blend
