// validate() and resolve() of TransferOptions (libblend/pipeline/transfer.h):
// every option checked before any stage runs, each error naming the option
// by its JSON path (libblend/pipeline/json.h).
#include "libblend/pipeline/option_check.h"
#include "libblend/pipeline/transfer.h"

namespace blend {

namespace detail {

void check(const Check& c, const solvers::LinearSolverOptions& o) {
  c.positive("tolerance", o.tolerance);
  c.at_least("max_iterations", o.max_iterations, 0);
  c.non_negative("refinement_threshold", o.refinement_threshold);
  c.at_least("max_refinement_steps", o.max_refinement_steps, 0);
  c.at_least("num_threads", o.num_threads, 0);
}

void check(const Check& c, const solvers::ArapParamOptions& o) {
  c.at_least("max_iterations", o.max_iterations, 0);
  c.non_negative("relative_tolerance", o.relative_tolerance);
  c.non_negative("energy_tolerance", o.energy_tolerance);
  c.range("step_fraction", o.step_fraction, 0.0, 1.0, true, true);
  c.at_least("threads", o.threads, 0);
  c.solver("backend", o.backend);
  check(c.sub("solver_options"), o.solver_options);
  c.int_range("anderson", o.anderson, 0, 50);
}

}  // namespace detail

namespace {

using detail::Check;
using detail::check;
using detail::fmt;

void check(const Check& c, const solvers::CotanOptions& o) {
  c.positive("max_cot", o.max_cot);
  c.non_negative("degenerate_area_ratio", o.degenerate_area_ratio);
}

void check(const Check& c, const solvers::ArapOptions& o) {
  c.non_negative("tolerance", o.tolerance);
  c.at_least("max_iterations", o.max_iterations, 0);
  c.int_range("anderson", o.anderson, 0, 50);
  c.at_least("num_threads", o.num_threads, 0);
  c.solver("backend", o.backend);
  check(c.sub("linear_solver"), o.linear_solver);
  check(c.sub("cotan"), o.cotan);
}

void check(const Check& c, const SegmentOptions& o) {
  c.positive("lambda", o.lambda);
  c.range("threshold", o.threshold, 0.0, 1.0, false, true);
  c.range("percentile", o.percentile, 0.0, 1.0, true, false);
  c.range("min_scale_fraction", o.min_scale_fraction, 0.0, 1.0, false, false);
  c.at_least("min_component_size", o.min_component_size, 1);
  c.at_least("erode", o.erode, 0);
  c.at_least("dilate", o.dilate, 0);
  c.range("refine_fraction", o.refine_fraction, 0.0, 1.0, true, true);
  c.range("capture_fraction", o.capture_fraction, 0.0, 1.0, true, true);
  c.at_least("capture_rings", o.capture_rings, 0);
  c.at_least("refine_rings", o.refine_rings, 1);
  c.range("refine_growth", o.refine_growth, 0.0, 10.0, false, false);
  c.range("wall_angle_deg", o.wall_angle_deg, 0.0, 90.0, true, false);
  c.solver("solver", o.solver);
  c.at_least("smoothing_max_iterations", o.smoothing_max_iterations, 0);
  c.solver("refine_solver", o.refine_solver);
  c.at_least("num_threads", o.num_threads, 0);
}

void check(const Check& c, const ThinPlateOptions& o) {
  c.solver("solver", o.solver);
  c.positive("tolerance", o.tolerance);
  c.at_least("multigrid_direct_size", o.multigrid_direct_size, 0);
  c.non_negative("refinement_threshold", o.refinement_threshold);
  c.at_least("max_refinement_steps", o.max_refinement_steps, 0);
  c.positive("max_residual", o.max_residual);
  c.at_least("num_threads", o.num_threads, 0);
}

void check(const Check& c, const solvers::AlignOptions& o) {
  c.non_negative("stretch_weight", o.stretch_weight);
  c.positive("loss_scale", o.loss_scale);
  c.int_range("warp_cells", o.warp_cells, 1, 64);
  c.range("collinear_tolerance", o.collinear_tolerance, 0.0, 1.0, false, true);
  c.at_least("max_iterations", o.max_iterations, 1);
}

void check(const Check& c, const FitOptions& o) {
  c.at_least("auto_references.k", o.auto_references.k, 2);
  c.positive("auto_references.max_distance", o.auto_references.max_distance);
  c.non_negative("auto_references.band", o.auto_references.band);
  c.at_least("region.rings", o.region.rings, 0);
  if (!(std::isfinite(o.region.radius) && o.region.radius >= 0.0))
    c.fail("region.radius", "must be finite and >= 0 (0: from the thin-plate's extent), got " +
                                fmt(o.region.radius));
  for (double r : o.region.seed_radius)
    if (!(std::isfinite(r) && r > 0.0)) c.fail("region.seed_radius", "radii must be positive");
  c.non_negative("geodesic_margin", o.geodesic_margin);
  c.non_negative("footprint_margin", o.footprint_margin);
  c.at_least("max_growths", o.max_growths, 0);
  if (!(std::isfinite(o.grow_factor) && o.grow_factor > 1.0))
    c.fail("grow_factor", "must be finite and > 1, got " + fmt(o.grow_factor));
  check(c.sub("parameterize.arap"), o.parameterize.arap);
  c.non_negative("parameterize.planar_tolerance", o.parameterize.planar_tolerance);
  c.non_negative("patch_energy_tolerance", o.patch_energy_tolerance);
  check(c.sub("align"), o.align);
  if (o.align_method == AlignMethod::Procrustes && o.align.model != solvers::AlignModel::rigid)
    c.fail("align.model", "'" + solvers::to_string(o.align.model) +
                              "' needs align_method 'ceres' (procrustes is rigid)");
  c.non_negative("map.tolerance", o.map.tolerance);
  c.range("project_outside", o.project_outside, 0.0, 1.0, false, true);
}

void check(const Check& c, const LatticeOptions& o) {
  c.range("ratio", o.ratio, 0.0, 1.0, true, false);
  c.at_least("min_vertices", o.min_vertices, 4);
  c.range("max_normal_deviation_deg", o.max_normal_deviation_deg, 0.0, 180.0, true, false);
  if (!(o.min_aspect_ratio == 0.0 || (std::isfinite(o.min_aspect_ratio) && o.min_aspect_ratio >= 1.0)))
    c.fail("min_aspect_ratio", "must be 0 (off) or >= 1, got " + fmt(o.min_aspect_ratio));
  check(c.sub("arap"), o.arap);
  c.solver("snap_solver", o.snap_solver);
  c.positive("locate_tolerance", o.locate_tolerance);
}

void check(const Check& c, const ReconstructOptions& o) {
  if (!has_reconstruction_method(o.method)) {
    std::string known;
    for (const auto& n : reconstruction_method_names()) known += (known.empty() ? "" : ", ") + n;
    c.fail("method", "unknown reconstruction method '" + o.method + "' (known: " + known + ")");
  }
  c.solver("solver", o.solver);
  c.at_least("num_threads", o.num_threads, 0);
  check(c.sub("arap"), o.arap);
  c.solver("biharmonic.backend", o.biharmonic.backend);
  check(c.sub("biharmonic.linear_solver"), o.biharmonic.linear_solver);
  check(c.sub("biharmonic.cotan"), o.biharmonic.cotan);
  c.non_negative("biharmonic.refinement_threshold", o.biharmonic.refinement_threshold);
  c.at_least("biharmonic.max_refinement_steps", o.biharmonic.max_refinement_steps, 0);
  check(c.sub("lattice"), o.lattice);
  for (const auto& [name, value] : o.parameters) {
    if (name.empty()) c.fail("parameters", "a parameter name is empty");
    if (!std::isfinite(value)) c.fail("parameters." + name, "must be finite");
  }
  c.positive("blend_width", o.blend_width);
  c.range("tail_anchor_fraction", o.tail_anchor_fraction, 0.0, 1.0, false, true);
}

}  // namespace

void validate(const TransferOptions& options) {
  const Check top{""};
  if (!options.solver.empty()) top.solver("solver", options.solver);
  top.at_least("num_threads", options.num_threads, 0);
  const TransferOptions o = resolve(options);
  check(top.sub("segment"), o.segment);
  check(top.sub("thin_plate"), o.thin_plate);
  check(top.sub("fit"), o.fit);
  check(top.sub("reconstruct"), o.reconstruct);
  const Check q = top.sub("quality");
  q.range("max_facing_away", o.quality.max_facing_away, 0.0, 1.0, false, false);
  q.range("max_feature_boundary", o.quality.max_feature_boundary, 0.0, 1.0, false, false);
  q.range("max_feature_share", o.quality.max_feature_share, 0.0, 1.0, false, false);
  q.range("max_area_distortion", o.quality.max_area_distortion, 1.0, 1e300, false, false);
  q.range("max_angle_distortion", o.quality.max_angle_distortion, 1.0, 1e300, false, false);
  q.at_least("max_flips", o.quality.max_flips, 0);
  q.range("max_mapped_stretch", o.quality.max_mapped_stretch, 1.0, 1e300, false, false);
}

TransferOptions resolve(const TransferOptions& options) {
  TransferOptions o = options;
  if (!o.solver.empty()) {
    o.segment.solver = o.solver;
    o.segment.refine_solver = o.solver;
    o.thin_plate.solver = o.solver;
    o.fit.parameterize.arap.backend = o.solver;
    o.reconstruct.solver = o.solver;
  }
  if (o.num_threads > 0) {
    o.segment.num_threads = o.num_threads;
    o.thin_plate.num_threads = o.num_threads;
    o.fit.parameterize.arap.threads = o.num_threads;
    o.reconstruct.num_threads = o.num_threads;
  }
  return o;
}

}  // namespace blend
