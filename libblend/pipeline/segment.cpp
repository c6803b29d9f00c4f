#include "libblend/pipeline/segment.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <cmath>
#include <sstream>
#include <limits>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/laplacian.h"
#include "libblend/core/topology.h"
#include "libblend/core/validate.h"
#include "libblend/pipeline/thinplate.h"
#include "solvers/common/timer.h"
#include "solvers/linear/quadratic.h"

namespace blend {

namespace {

[[noreturn]] void bad_option(const std::string& what) {
  throw InvalidInput("segment: invalid option " + what);
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

void check_options(const SegmentOptions& o) {
  if (!(std::isfinite(o.lambda) && o.lambda > 0.0))
    bad_option("lambda = " + fmt(o.lambda) + " (must be finite and > 0)");
  if (o.smoothing_max_iterations < 0)
    bad_option("smoothing_max_iterations = " + std::to_string(o.smoothing_max_iterations) +
               " (must be >= 0)");
  if (!(o.threshold >= 0.0 && o.threshold < 1.0))
    bad_option("threshold = " + fmt(o.threshold) + " (must be in [0, 1))");
  if (!(o.percentile > 0.0 && o.percentile <= 1.0))
    bad_option("percentile = " + fmt(o.percentile) + " (must be in (0, 1])");
  if (!(o.min_scale_fraction >= 0.0 && o.min_scale_fraction <= 1.0))
    bad_option("min_scale_fraction = " + fmt(o.min_scale_fraction) + " (must be in [0, 1])");
  if (o.min_component_size < 1)
    bad_option("min_component_size = " + std::to_string(o.min_component_size) +
               " (must be >= 1)");
  if (o.erode < 0) bad_option("erode = " + std::to_string(o.erode) + " (must be >= 0)");
  if (o.dilate < 0) bad_option("dilate = " + std::to_string(o.dilate) + " (must be >= 0)");
  if (!(o.refine_fraction > 0.0 && o.refine_fraction < 1.0))
    bad_option("refine_fraction = " + fmt(o.refine_fraction) + " (must be in (0, 1))");
  if (!(o.capture_fraction > 0.0 && o.capture_fraction < 1.0))
    bad_option("capture_fraction = " + fmt(o.capture_fraction) + " (must be in (0, 1))");
  if (o.capture_rings < 0)
    bad_option("capture_rings = " + std::to_string(o.capture_rings) + " (must be >= 0)");
  if (o.num_threads < 0)
    bad_option("num_threads = " + std::to_string(o.num_threads) + " (must be >= 0)");
  if (o.refine_rings < 1)
    bad_option("refine_rings = " + std::to_string(o.refine_rings) + " (must be >= 1)");
  if (!(o.refine_growth >= 0.0 && o.refine_growth <= 10.0))
    bad_option("refine_growth = " + fmt(o.refine_growth) + " (must be in [0, 10])");
  if (!(o.wall_angle_deg > 0.0 && o.wall_angle_deg <= 90.0))
    bad_option("wall_angle_deg = " + fmt(o.wall_angle_deg) + " (must be in (0, 90])");
}

/// Robust scale of a non-negative field; 0 when the field is below `floor`.
double robust_scale(const std::vector<double>& f, double percentile, double min_fraction,
                    double floor) {
  const double mx = f.empty() ? 0.0 : *std::max_element(f.begin(), f.end());
  if (!(mx > floor)) return 0.0;
  return std::max({quantile(f, percentile), min_fraction * mx, floor});
}

std::string quantile_text(const std::array<double, 5>& q) {
  return "min " + fmt(q[0]) + ", median " + fmt(q[1]) + ", 90% " + fmt(q[2]) + ", 99% " +
         fmt(q[3]) + ", max " + fmt(q[4]);
}

int count_set(const std::vector<std::uint8_t>& m) {
  return static_cast<int>(std::count(m.begin(), m.end(), std::uint8_t{1}));
}

std::vector<int> indices_of(const std::vector<std::uint8_t>& m, std::uint8_t value) {
  std::vector<int> out;
  for (std::size_t i = 0; i < m.size(); ++i)
    if (m[i] == value) out.push_back(static_cast<int>(i));
  return out;
}


/// The height field of step 6: the thin-plate B over the region D (each
/// feature component grown by its rings, boundary excluded) and every vertex's height |(P − B)·n_B| off it (0 outside D).
struct PlateHeights {
  std::vector<std::uint8_t> region;
  std::vector<int> free;
  std::vector<double> height;
  Components parts;          ///< connected parts of D
  std::vector<double> peak;  ///< highest height per part
  MatX3 plate_face_normals;
  double residual = 0.0;
};

/// Fills `out` for the feature set `mask`. Returns false when D is empty,
/// the whole patch, or has a part with no fixed vertex to anchor the plate.
/// The plate's region for the feature set `mask`: each component grown by
/// max(refine_rings, ceil(refine_growth · its half-width in rings)) rings,
/// boundary excluded: the plate's rim must clear the feature's tail.
std::vector<std::uint8_t> plate_region(const Mesh& patch,
                                       const std::vector<std::uint8_t>& on_boundary,
                                       const SegmentOptions& o,
                                       const std::vector<std::uint8_t>& mask,
                                       int& rings_max) {
  const std::size_t n = mask.size();
  const auto depth = ring_distance(patch, indices_of(mask, 0));
  const Components seeds = connected_components(patch, mask);
  std::vector<std::uint8_t> region(n, 0);
  for (const auto& members : seeds.members()) {
    int half_width = 0;
    for (int v : members) half_width = std::max(half_width, depth[static_cast<std::size_t>(v)]);
    const int rings = std::max(o.refine_rings,
                               static_cast<int>(std::ceil(o.refine_growth * half_width)));
    rings_max = std::max(rings_max, rings);
    for (int v : k_ring(patch, members, rings)) region[static_cast<std::size_t>(v)] = 1;
  }
  for (std::size_t v = 0; v < n; ++v)
    if (on_boundary[v]) region[v] = 0;
  return region;
}

bool plate_heights(const Mesh& patch, const SparseMatrix& L, const ConstPointsMap& P,
                   const std::vector<std::uint8_t>& on_boundary, const SegmentOptions& o,
                   const std::vector<std::uint8_t>& mask, PlateHeights& out,
                   SegmentDiagnostics& diag, std::vector<std::string>& warnings) {
  const int n = static_cast<int>(mask.size());
  out.region = plate_region(patch, on_boundary, o, mask, diag.refine_rings_max);
  out.free = indices_of(out.region, 1);
  diag.refine_region = static_cast<int>(out.free.size());
  if (out.free.empty() || static_cast<int>(out.free.size()) == n) return false;
  ThinPlateOptions tpo;
  tpo.solver = o.refine_solver;
  tpo.num_threads = o.num_threads;
  ThinPlateSolver plate;
  try {
    plate.precompute(patch, out.free, tpo, L);
  } catch (const TopologyError& e) {
    // A component of the patch without a fixed vertex (no boundary and the
    // region covers it): the plate is undetermined there.
    warnings.push_back(std::string("height refinement skipped: ") + e.what());
    return false;
  }
  const MatX3 B = plate.solve(P);
  const MatX3 nB = vertex_normals(patch, B);
  out.plate_face_normals = face_normals(patch, B);
  out.height.assign(static_cast<std::size_t>(n), 0.0);
  for (int v : out.free) {
    const double h = (P.row(v) - B.row(v)).dot(nB.row(v));
    out.height[static_cast<std::size_t>(v)] = std::isfinite(h) ? std::abs(h) : 0.0;
  }
  out.parts = connected_components(patch, out.region);
  out.peak.assign(static_cast<std::size_t>(out.parts.count), 0.0);
  for (int v : out.free) {
    double& pk = out.peak[static_cast<std::size_t>(out.parts.label[static_cast<std::size_t>(v)])];
    pk = std::max(pk, out.height[static_cast<std::size_t>(v)]);
  }
  out.residual = plate.diagnostics().relative_residual;
  return true;
}

/// Whether every vertex a pass may add (`reach` ≥ 0: within refine_rings of
/// the set, off the boundary) lies in the plate's region, where the heights
/// are defined.
bool plate_covers_reach(const PlateHeights& plate, const std::vector<std::uint8_t>& on_boundary,
                        const std::vector<int>& reach) {
  for (std::size_t v = 0; v < reach.size(); ++v)
    if (reach[v] >= 0 && !plate.region[v] && !on_boundary[v]) return false;
  return true;
}

/// One pass of the height selection (step 6 of the header): the feature set
/// becomes the vertices of D that stand off the plate by more than
/// `fraction` of their part's peak, within refine_rings of `mask` (`reach`,
/// the ring distance from the set up to refine_rings) and of `limit`, when
/// given, plus the feet of walls. Returns whether the set changed.
bool select_by_height(const Mesh& patch, const MatX3& patch_face_normals, const SegmentOptions& o,
                      double fraction, const std::vector<int>* limit, const PlateHeights& plate,
                      const std::vector<int>& reach, std::vector<std::uint8_t>& mask,
                      SegmentDiagnostics& diag) {
  const int n = static_cast<int>(mask.size());
  const auto& height = plate.height;
  const auto& region = plate.region;
  // Additions stay within refine_rings of the score set (the plate's region
  // may reach farther, to clear a tail): on a surface that is not plate-like
  // at the region's scale the height never spreads the set far.
  std::vector<std::uint8_t> out(static_cast<std::size_t>(n), 0);
  for (int v : plate.free) {
    if (reach[static_cast<std::size_t>(v)] < 0) continue;
    if (limit && (*limit)[static_cast<std::size_t>(v)] < 0) continue;
    const double pk =
        plate.peak[static_cast<std::size_t>(plate.parts.label[static_cast<std::size_t>(v)])];
    out[static_cast<std::size_t>(v)] = pk > 0.0 && height[static_cast<std::size_t>(v)] > fraction * pk;
  }
  // A repeated pass (limit given) grows only down a decaying tail: a vertex
  // new to the set needs a neighbour in the set standing higher off the
  // plate. Where the height stops falling — the plate's own mismatch on a
  // curved support, or noise — the growth stops.
  if (limit) {
    std::vector<std::uint8_t> grown = out;
    for (int v : plate.free) {
      const auto sv = static_cast<std::size_t>(v);
      if (!out[sv] || mask[sv]) continue;
      bool falls = false;
      for (auto w : patch.vv_range(VH(v)))
        falls = falls || (mask[static_cast<std::size_t>(w.idx())] &&
                          height[static_cast<std::size_t>(w.idx())] > height[sv]);
      if (!falls) grown[sv] = 0;
    }
    out = std::move(grown);
  }
  // The foot of a wall: a face steeper than wall_angle_deg against the plate
  // that reaches a feature vertex brings its other region vertices in (the
  // grid vertices at the foot of a vertical wall stand 0 off the plate).
  const double cos_wall = std::cos(o.wall_angle_deg * 3.14159265358979323846 / 180.0);
  std::vector<std::uint8_t> foot(static_cast<std::size_t>(n), 0);
  for (auto fh : patch.faces()) {
    const int f = fh.idx();
    if (patch_face_normals.row(f).dot(plate.plate_face_normals.row(f)) >= cos_wall) continue;
    bool reaches = false;
    for (auto fv : patch.fv_range(fh)) reaches = reaches || out[static_cast<std::size_t>(fv.idx())];
    if (!reaches) continue;
    for (auto fv : patch.fv_range(fh))
      if (region[static_cast<std::size_t>(fv.idx())] && !out[static_cast<std::size_t>(fv.idx())] &&
          reach[static_cast<std::size_t>(fv.idx())] >= 0)
        foot[static_cast<std::size_t>(fv.idx())] = 1;
  }
  for (int v = 0; v < n; ++v) out[static_cast<std::size_t>(v)] |= foot[static_cast<std::size_t>(v)];
  diag.refine_wall_feet = count_set(foot);
  int added = 0, removed = 0;
  for (int v = 0; v < n; ++v) {
    added += out[static_cast<std::size_t>(v)] && !mask[static_cast<std::size_t>(v)];
    removed += !out[static_cast<std::size_t>(v)] && mask[static_cast<std::size_t>(v)];
  }
  diag.refine_added = added;
  diag.refine_removed = removed;
  const bool changed = out != mask;
  mask = std::move(out);
  return changed;
}

}  // namespace

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  q = std::clamp(q, 0.0, 1.0);
  const auto k = static_cast<std::size_t>(std::llround(q * static_cast<double>(values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

SegmentResult segment(const Mesh& patch, const SegmentOptions& options) {
  const Timer t_start;
  check_options(options);
  const int n = static_cast<int>(patch.n_vertices());
  if (n == 0 || patch.n_faces() == 0) throw InvalidInput("segment: the patch is empty");
  require_valid(validate(patch), "segment: patch", /*allow_isolated=*/false);

  SegmentResult res;
  auto& diag = res.diagnostics;
  const Components mesh_cc = connected_components(patch);
  const auto loops = boundary_loops(patch);
  diag.mesh_components = mesh_cc.count;
  diag.boundary_loops = static_cast<int>(loops.size());
  if (mesh_cc.count != 1 || loops.size() != 1) {
    const std::string what = "the patch has " + std::to_string(mesh_cc.count) +
                             " connected component(s) and " + std::to_string(loops.size()) +
                             " boundary loop(s), not a single-boundary disk";
    if (options.require_disk) throw TopologyError("segment: " + what);
    res.warnings.push_back(what + ": components are segmented independently and every "
                                  "boundary loop is treated like the outer boundary");
  }
  std::vector<std::uint8_t> on_boundary(static_cast<std::size_t>(n), 0);
  for (const auto& loop : loops)
    for (int v : loop) on_boundary[static_cast<std::size_t>(v)] = 1;

  // 1. One implicit smoothing step (M − tL) S = M P.
  Timer t0;
  const ConstPointsMap P = points(patch);
  const SparseMatrix L = cotan_laplacian(patch);
  const SparseMatrix M = mass_matrix(patch, MassType::Voronoi);
  diag.mean_edge_length = mean_edge_length(patch);
  diag.time_step = options.lambda * diag.mean_edge_length * diag.mean_edge_length;
  const SparseMatrix A = M - diag.time_step * L;
  // Solved for the displacement E = P − S itself: (M − tL) S = M P is
  // (M − tL) E = −t L P, with E = 0 on a held boundary. Its right-hand side
  // is the detail's own size, so an iterative backend's relative tolerance
  // is relative to the detail, not to the coordinates.
  const Eigen::MatrixXd tLP = diag.time_step * (L * Eigen::MatrixXd(P));
  Eigen::MatrixXd E;
  const std::vector<int> boundary = indices_of(on_boundary, 1);
  auto smooth_with = [&](const std::string& backend) {
    solvers::LinearSolverOptions lo;
    lo.max_iterations = options.smoothing_max_iterations;
    lo.num_threads = options.num_threads;
    if (options.fix_boundary && !boundary.empty()) {
      solvers::FixedQuadratic fq;
      fq.precompute(A, boundary, backend, lo);
      const Eigen::MatrixXd Y =
          Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(boundary.size()), 3);
      E = fq.solve(Y, tLP);  // minimises ½EᵀAE + (tLP)ᵀE: A_ff E_f = −(tLP)_f
      diag.smoothing_solve = fq.last_report();
    } else {
      auto solver = solvers::make_linear_solver(backend, lo);
      solver->compute(A);
      E = solver->solve(-tLP);
      diag.smoothing_solve = solver->last_report();
    }
  };
  std::string used = options.solver;
  smooth_with(used);
  if (!diag.smoothing_solve.converged && used == "cg-jacobi") {
    // A badly shaped mesh (tiny or degenerate faces) can make the default
    // iterative solve slow to converge: fall back to a factorization.
    res.warnings.push_back("smoothing: cg-jacobi did not converge (" +
                           std::to_string(diag.smoothing_solve.iterations) +
                           " iterations, relative residual " +
                           fmt(diag.smoothing_solve.relative_residual) +
                           "); solved with cholmod instead");
    used = "cholmod";
    smooth_with(used);
  }
  if (!E.allFinite()) throw SolverError("segment: the smoothing solve produced non-finite values");
  if (!diag.smoothing_solve.converged) {
    throw SolverError("segment: the smoothing solve (" + used + ") did not converge: " +
                      std::to_string(diag.smoothing_solve.iterations) +
                      " iterations, relative residual " +
                      fmt(diag.smoothing_solve.relative_residual));
  }
  res.smoothed = Eigen::MatrixXd(P) - E;
  diag.seconds_smoothing = t0.seconds();

  // 2–4. Displacement, normal rotation, normalised score.
  t0.restart();
  res.displacement.resize(static_cast<std::size_t>(n));
  res.rotation.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    res.displacement[static_cast<std::size_t>(i)] = (P.row(i) - res.smoothed.row(i)).norm();
  if (options.rotation == RotationMeasure::VertexNormals) {
    const MatX3 nP = vertex_normals(patch);
    const MatX3 nS = vertex_normals(patch, res.smoothed);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d a = nP.row(i), b = nS.row(i);
      res.rotation[static_cast<std::size_t>(i)] = std::atan2(a.cross(b).norm(), a.dot(b));
    }
  }
  if (options.rotation == RotationMeasure::FaceMin) {
    // Per-face rotation, then the smallest over each vertex's faces: a
    // vertex next to a sharp edge keeps the faces that did not rotate, so the
    // score does not spread one ring beyond the feature.
    const MatX3 fP = face_normals(patch);
    const MatX3 fS = face_normals(patch, res.smoothed);
    Eigen::VectorXd angle(fP.rows());
    for (Eigen::Index f = 0; f < fP.rows(); ++f) {
      const Eigen::Vector3d a = fP.row(f), b = fS.row(f);
      angle[f] = std::atan2(a.cross(b).norm(), a.dot(b));
    }
    for (int i = 0; i < n; ++i) {
      double mn = std::numeric_limits<double>::infinity();
      for (auto fh : patch.vf_range(VH(i))) mn = std::min(mn, angle[fh.idx()]);
      res.rotation[static_cast<std::size_t>(i)] = std::isfinite(mn) ? mn : 0.0;
    }
  }
  // Below these floors a field is round-off (a flat patch), not detail.
  const double floor_d = 1e-8 * diag.mean_edge_length, floor_r = 1e-8;
  diag.scale_displacement =
      robust_scale(res.displacement, options.percentile, options.min_scale_fraction, floor_d);
  diag.scale_rotation =
      robust_scale(res.rotation, options.percentile, options.min_scale_fraction, floor_r);
  res.score.resize(static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < res.score.size(); ++i) {
    const double fd = diag.scale_displacement > 0.0
                          ? std::min(res.displacement[i] / diag.scale_displacement, 1.0)
                          : 0.0;
    const double fr =
        diag.scale_rotation > 0.0 ? std::min(res.rotation[i] / diag.scale_rotation, 1.0) : 0.0;
    res.score[i] = options.combine == ScoreCombination::Max ? std::max(fd, fr) : 0.5 * (fd + fr);
  }
  {
    std::vector<double> sorted = res.score;
    std::sort(sorted.begin(), sorted.end());
    const double qs[5] = {0.0, 0.5, 0.9, 0.99, 1.0};
    for (int k = 0; k < 5; ++k)
      diag.score_quantiles[static_cast<std::size_t>(k)] =
          sorted[static_cast<std::size_t>(std::llround(qs[k] * (n - 1)))];
  }
  diag.seconds_scores = t0.seconds();

  // Threshold.
  t0.restart();
  const double tau = options.threshold;
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(n), 0);
  for (int i = 0; i < n; ++i) mask[static_cast<std::size_t>(i)] = res.score[static_cast<std::size_t>(i)] > tau;
  diag.above_threshold = count_set(mask);
  const auto& q = diag.score_quantiles;
  if (diag.above_threshold == 0) {
    std::string msg = "segment: no vertex has a feature score R above the threshold " +
                      fmt(tau) + " (R quantiles: " + quantile_text(q) + "); ";
    if (q[4] > 0.0)
      msg += "try a lower threshold, e.g. " + fmt(0.5 * q[4]) + " (half the maximum)";
    else
      msg += "the patch has no detail at all (R = 0 everywhere: it is smooth to round-off)";
    throw InvalidInput(msg);
  }
  if (diag.above_threshold == n)
    throw InvalidInput("segment: every vertex has a feature score R above the threshold " +
                       fmt(tau) + " (R quantiles: " + quantile_text(q) +
                       "); try a higher threshold, e.g. " + fmt(q[1]) + " (the median)");

  // 5a. Drop small components.
  if (options.min_component_size > 1) {
    const Components cc = connected_components(patch, mask);
    for (const auto& members : cc.members()) {
      if (static_cast<int>(members.size()) >= options.min_component_size) continue;
      for (int v : members) mask[static_cast<std::size_t>(v)] = 0;
      diag.dropped_small += static_cast<int>(members.size());
    }
    if (count_set(mask) == 0)
      throw InvalidInput("segment: all " + std::to_string(diag.above_threshold) +
                         " vertices above the threshold " + fmt(tau) +
                         " lie in components smaller than min_component_size = " +
                         std::to_string(options.min_component_size) +
                         "; lower min_component_size or the threshold (R quantiles: " +
                         quantile_text(q) + ")");
  }
  // 5b. Fill smooth islands enclosed by features.
  if (options.fill_holes) {
    std::vector<std::uint8_t> smooth_mask(mask.size());
    for (std::size_t i = 0; i < mask.size(); ++i) smooth_mask[i] = !mask[i];
    const Components sc = connected_components(patch, smooth_mask);
    const auto members = sc.members();
    std::vector<std::uint8_t> keep(static_cast<std::size_t>(sc.count), 0);
    // Largest smooth region per mesh component without boundary.
    std::vector<int> largest(static_cast<std::size_t>(mesh_cc.count), -1);
    std::vector<std::uint8_t> comp_has_boundary(static_cast<std::size_t>(mesh_cc.count), 0);
    for (int v : boundary)
      comp_has_boundary[static_cast<std::size_t>(mesh_cc.label[static_cast<std::size_t>(v)])] = 1;
    for (int c = 0; c < sc.count; ++c) {
      const auto& mem = members[static_cast<std::size_t>(c)];
      const int mc = mesh_cc.label[static_cast<std::size_t>(mem.front())];
      if (comp_has_boundary[static_cast<std::size_t>(mc)]) {
        for (int v : mem)
          if (on_boundary[static_cast<std::size_t>(v)]) {
            keep[static_cast<std::size_t>(c)] = 1;
            break;
          }
      } else {
        int& best = largest[static_cast<std::size_t>(mc)];
        if (best < 0 || members[static_cast<std::size_t>(best)].size() < mem.size()) best = c;
      }
    }
    for (int c : largest)
      if (c >= 0) keep[static_cast<std::size_t>(c)] = 1;
    for (int c = 0; c < sc.count; ++c) {
      if (keep[static_cast<std::size_t>(c)]) continue;
      for (int v : members[static_cast<std::size_t>(c)]) mask[static_cast<std::size_t>(v)] = 1;
      diag.added_fill += static_cast<int>(members[static_cast<std::size_t>(c)].size());
    }
  }
  // 5c. Erode: the Laplacian scores reach about one ring beyond a sharp
  // feature; take it back.
  if (options.erode > 0) {
    const int before = count_set(mask);
    const auto near = ring_distance(patch, indices_of(mask, 0), options.erode);
    for (int i = 0; i < n; ++i)
      if (mask[static_cast<std::size_t>(i)] && near[static_cast<std::size_t>(i)] > 0)
        mask[static_cast<std::size_t>(i)] = 0;
    diag.removed_erosion = before - count_set(mask);
  }
  // 6. Height refinement against the thin-plate of the grown region.
  res.height.assign(static_cast<std::size_t>(n), 0.0);
  if (options.split != SplitMethod::paper) {
    const Timer t_refine;
    // The plate holds the boundary, so the refinement leaves it smooth.
    int boundary_features = 0;
    for (int v : boundary) boundary_features += mask[static_cast<std::size_t>(v)];
    const bool whole = options.split == SplitMethod::whole;
    const double fraction = whole ? options.capture_fraction : options.refine_fraction;
    PlateHeights plate;
    diag.refined = plate_heights(patch, L, P, on_boundary, options, mask, plate, diag, res.warnings);
    if (diag.refined) {
      const MatX3 fP = face_normals(patch);
      int factorizations = 1;
      const auto reach_of = [&] {
        return ring_distance(patch, indices_of(mask, 1), options.refine_rings);
      };
      select_by_height(patch, fP, options, fraction, nullptr, plate, reach_of(), mask, diag);
      if (whole && options.capture_rings > 0) {
        // Each pass may add refine_rings rings; within capture_rings of the
        // first pass's set. A pass reuses the last plate while the vertices
        // it may add (within refine_rings of the set) lie in the plate's
        // region, and grows a new one from the set otherwise: a wide
        // feature's region, grown by half its width, serves several passes.
        const int first = count_set(mask);
        const auto limit = ring_distance(patch, indices_of(mask, 1), options.capture_rings);
        const int passes =
            (options.capture_rings + options.refine_rings - 1) / options.refine_rings;
        bool stopped = false;
        for (int pass = 0; pass < passes && !stopped; ++pass) {
          const auto reach = reach_of();
          if (!plate_covers_reach(plate, on_boundary, reach)) {
            if (!plate_heights(patch, L, P, on_boundary, options, mask, plate, diag, res.warnings))
              break;
            ++factorizations;
          }
          ++diag.capture_passes;
          stopped =
              !select_by_height(patch, fP, options, fraction, &limit, plate, reach, mask, diag);
        }
        diag.capture_added = count_set(mask) - first;
      }
      diag.refine_factorizations = factorizations;
      diag.refine_solve_residual = plate.residual;
      res.height = std::move(plate.height);
    }
    if (diag.refined) diag.removed_boundary += boundary_features;
    if (diag.refined && options.min_component_size > 1) {
      const Components cc = connected_components(patch, mask);
      for (const auto& members : cc.members()) {
        if (static_cast<int>(members.size()) >= options.min_component_size) continue;
        for (int v : members) mask[static_cast<std::size_t>(v)] = 0;
        diag.dropped_small += static_cast<int>(members.size());
      }
    }
    diag.seconds_refine = t_refine.seconds();
  }
  // 5d. Dilate.
  if (options.dilate > 0) {
    const int before = count_set(mask);
    for (int v : k_ring(patch, indices_of(mask, 1), options.dilate))
      mask[static_cast<std::size_t>(v)] = 1;
    diag.added_dilation = count_set(mask) - before;
  }
  // 5e. Boundary vertices smooth.
  if (options.force_boundary_smooth) {
    for (int v : boundary) {
      if (mask[static_cast<std::size_t>(v)]) ++diag.removed_boundary;
      mask[static_cast<std::size_t>(v)] = 0;
    }
  }
  const int n_feature = count_set(mask);
  if (n_feature == 0)
    throw InvalidInput("segment: the clean-up left no feature vertex (" +
                       std::to_string(diag.above_threshold) +
                       " above the threshold, all on the patch boundary or dropped); lower "
                       "the threshold (R quantiles: " + quantile_text(q) + ")");
  if (n_feature == n)
    throw InvalidInput("segment: after clean-up every vertex is a feature (" +
                       std::to_string(diag.above_threshold) + " above the threshold " +
                       fmt(tau) + ", dilated by " + std::to_string(options.dilate) +
                       " rings); raise the threshold or reduce the dilation");

  // Components and boundary contact.
  const Components fc = connected_components(patch, mask);
  const bool has_height = res.height.size() == static_cast<std::size_t>(n);
  for (auto& members : fc.members()) {
    FeatureComponent comp;
    // A tail below the height split's level (refine_fraction of the peak)
    // that reaches the boundary is not a feature at the boundary.
    double peak = 0.0;
    if (has_height)
      for (int v : members) peak = std::max(peak, res.height[static_cast<std::size_t>(v)]);
    for (int v : members) {
      comp.max_score = std::max(comp.max_score, res.score[static_cast<std::size_t>(v)]);
      if (comp.touches_boundary) continue;
      if (has_height && peak > 0.0 &&
          !(res.height[static_cast<std::size_t>(v)] > options.refine_fraction * peak))
        continue;
      const VH vh(v);
      if (on_boundary[static_cast<std::size_t>(v)]) comp.touches_boundary = true;
      for (auto vv : patch.vv_range(vh))
        if (on_boundary[static_cast<std::size_t>(vv.idx())]) comp.touches_boundary = true;
    }
    comp.vertices = std::move(members);
    std::sort(comp.vertices.begin(), comp.vertices.end());
    if (comp.touches_boundary) {
      res.warnings.push_back(
          "feature component " + std::to_string(res.components.size()) + " (" +
          std::to_string(comp.vertices.size()) + " vertices, first vertex " +
          std::to_string(comp.vertices.front()) +
          ") touches the patch boundary: the boundary is held fixed, so the thin-plate "
          "cannot remove this feature where it meets the boundary");
    }
    res.components.push_back(std::move(comp));
  }
  res.is_feature = mask;
  res.feature = indices_of(mask, 1);
  res.smooth = indices_of(mask, 0);
  diag.seconds_cleanup = t0.seconds();
  diag.seconds_total = t_start.seconds();
  return res;
}

}  // namespace blend
