#include "libblend/pipeline/reconstruct.h"

#include <algorithm>
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numeric>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/topology.h"
#include "libblend/pipeline/detail_frames.h"
#include "libblend/pipeline/region.h"
#include "libblend/pipeline/segment.h"
#include "solvers/common/registry.h"
#include "solvers/common/timer.h"

namespace blend {

namespace {


MatX3 smooth_rows(const MatX3& X, const std::vector<int>& idx) {
  MatX3 out(static_cast<Eigen::Index>(idx.size()), 3);
  for (size_t k = 0; k < idx.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = X.row(idx[k]);
  return out;
}

solvers::BiharmonicOptions biharmonic_options(const ReconstructOptions& o) {
  solvers::BiharmonicOptions b = o.biharmonic;
  b.backend = o.solver;
  return b;
}

// ---- built-in methods --------------------------------------------------------

/// The constrained deformers of one (patch, smooth set, options), built by
/// prepare() or on first use; deform() reuses them when its problem matches.
class PreparedDeformers {
 public:
  bool matches(const Mesh& patch, const Mesh& thin_plate, const std::vector<int>& smooth,
               const ReconstructOptions& o) const {
    return patch_ == &patch && n_ == patch.n_vertices() && thin_plate_ == &thin_plate &&
           smooth_ == smooth &&
           solver_ == o.solver && threads_ == o.num_threads &&
           tail_anchor_fraction_ == o.tail_anchor_fraction;
  }
  void remember(const Mesh& patch, const Mesh& thin_plate, const std::vector<int>& smooth,
                const ReconstructOptions& o) {
    patch_ = &patch;
    thin_plate_ = &thin_plate;
    tail_anchor_fraction_ = o.tail_anchor_fraction;
    n_ = patch.n_vertices();
    smooth_ = smooth;
    solver_ = o.solver;
    threads_ = o.num_threads;
  }

  solvers::BiharmonicDeformer biharmonic;
  bool has_biharmonic = false;
  solvers::ArapDeformer arap;
  bool has_arap = false;
  /// Feature vertices ARAP holds at the transported detail (after the
  /// smooth ones in the deformer's constrained set).
  std::vector<int> anchors;

 private:
  const Mesh* patch_ = nullptr;
  const Mesh* thin_plate_ = nullptr;  // the tail anchors are measured on it
  std::size_t n_ = 0;
  std::vector<int> smooth_;
  std::string solver_;
  int threads_ = 0;
  double tail_anchor_fraction_ = 0.0;
};

class BiharmonicMethod final : public ReconstructionMethod {
 public:
  std::string name() const override { return "biharmonic"; }
  void prepare(const ReconstructionSetup& s, const ReconstructOptions& o) override {
    prepared_ = PreparedDeformers();
    prepared_.biharmonic.precompute(points(s.patch), faces(s.patch), s.smooth, biharmonic_options(o));
    prepared_.has_biharmonic = true;
    prepared_.remember(s.patch, s.thin_plate, s.smooth, o);
  }
  MethodOutput deform(const ReconstructionProblem& p, const ReconstructOptions& o) override {
    if (!prepared_.matches(p.patch, p.thin_plate, p.smooth, o) || !prepared_.has_biharmonic)
      prepare({p.patch, p.thin_plate, p.smooth}, o);
    const auto r = prepared_.biharmonic.solve_targets(smooth_rows(p.fitted, p.smooth));
    MethodOutput out;
    out.positions = r.positions;
    out.relative_residual = r.relative_residual;
    out.seconds_precompute = r.precompute_seconds;
    out.seconds_solve = r.solve_seconds;
    out.metrics["refinement_steps"] = r.refinement_steps;
    return out;
  }

 private:
  PreparedDeformers prepared_;
};

class ArapMethod final : public ReconstructionMethod {
 public:
  std::string name() const override { return "arap"; }
  void prepare(const ReconstructionSetup& s, const ReconstructOptions& o) override {
    prepared_ = PreparedDeformers();
    const MatX3 V0 = points(s.patch);
    const MatX3i F = faces(s.patch);
    if (o.arap_initial_guess == ArapInitialGuess::Biharmonic) {
      prepared_.biharmonic.precompute(V0, F, s.smooth, biharmonic_options(o));
      prepared_.has_biharmonic = true;
    }
    prepared_.anchors = tail_anchors(s.patch, s.thin_plate, s.smooth, o.tail_anchor_fraction);
    std::vector<int> constrained = s.smooth;
    constrained.insert(constrained.end(), prepared_.anchors.begin(), prepared_.anchors.end());
    prepared_.arap.precompute(V0, F, constrained, arap_options(o));
    prepared_.has_arap = true;
    prepared_.remember(s.patch, s.thin_plate, s.smooth, o);
  }
  MethodOutput deform(const ReconstructionProblem& p, const ReconstructOptions& o) override {
    if (!prepared_.matches(p.patch, p.thin_plate, p.smooth, o) || !prepared_.has_arap ||
        (o.arap_initial_guess == ArapInitialGuess::Biharmonic && !prepared_.has_biharmonic))
      prepare({p.patch, p.thin_plate, p.smooth}, o);
    try {
      // Iteration options may differ from the preparation's; the others
      // (energy, cotangent rule) need a new factorization.
      prepared_.arap.set_options(arap_options(o));
    } catch (const solvers::SolverError&) {
      prepare({p.patch, p.thin_plate, p.smooth}, o);
    }
    const MatX3 targets = smooth_rows(p.fitted, p.smooth);
    const auto ns = static_cast<Eigen::Index>(p.smooth.size());
    MatX3 held(ns + static_cast<Eigen::Index>(prepared_.anchors.size()), 3);
    held.topRows(ns) = targets;
    if (!prepared_.anchors.empty())
      held.bottomRows(static_cast<Eigen::Index>(prepared_.anchors.size())) =
          transported_detail(p.patch, p.thin_plate, p.fitted, prepared_.anchors);
    MethodOutput out;
    out.metrics["tail_anchors"] = static_cast<double>(prepared_.anchors.size());
    MatX3 guess;
    switch (o.arap_initial_guess) {
      case ArapInitialGuess::Biharmonic: {
        const auto r = prepared_.biharmonic.solve_targets(targets);
        guess = r.positions;
        out.seconds_precompute += r.precompute_seconds;
        out.seconds_solve += r.solve_seconds;
        out.metrics["biharmonic_seconds"] = r.precompute_seconds + r.solve_seconds;
        out.metrics["biharmonic_relative_residual"] = r.relative_residual;
        break;
      }
      case ArapInitialGuess::Fitted: guess = p.fitted; break;
      case ArapInitialGuess::Rest: guess = points(p.patch); break;
      case ArapInitialGuess::Detail: {
        // Only the free rows matter: the solve replaces the held ones by
        // their targets.
        const Timer t;
        std::vector<std::uint8_t> held_mask(static_cast<std::size_t>(p.patch.n_vertices()), 0);
        for (int i : p.smooth) held_mask[static_cast<std::size_t>(i)] = 1;
        for (int i : prepared_.anchors) held_mask[static_cast<std::size_t>(i)] = 1;
        std::vector<int> free;
        for (std::size_t i = 0; i < held_mask.size(); ++i)
          if (!held_mask[i]) free.push_back(static_cast<int>(i));
        guess = p.fitted;
        const MatX3 detail = transported_detail(p.patch, p.thin_plate, p.fitted, free);
        for (std::size_t k = 0; k < free.size(); ++k)
          guess.row(free[k]) = detail.row(static_cast<Eigen::Index>(k));
        out.metrics["detail_guess_seconds"] = t.seconds();
        break;
      }
    }
    const auto r = prepared_.arap.solve(held, guess);
    out.positions = r.positions;
    out.iterations = r.iterations;
    out.converged = r.converged;
    out.energy = r.energy;
    out.relative_residual = r.max_relative_residual;
    out.seconds_precompute += r.precompute_seconds;
    out.seconds_solve += r.solve_seconds;
    out.metrics["arap_precompute_seconds"] = r.precompute_seconds;
    out.metrics["arap_solve_seconds"] = r.solve_seconds;
    out.metrics["arap_local_step_seconds"] = r.local_step_seconds;
    out.metrics["arap_global_step_seconds"] = r.global_step_seconds;
    out.metrics["arap_anderson_rejected"] = r.anderson_rejected;
    if (!r.converged)
      out.warnings.push_back("ARAP stopped after " + std::to_string(r.iterations) +
                             " iterations without reaching the tolerance");
    return out;
  }

 private:
  static solvers::ArapOptions arap_options(const ReconstructOptions& o) {
    solvers::ArapOptions ao = o.arap;
    ao.backend = o.solver;
    ao.num_threads = o.num_threads;
    return ao;
  }
  PreparedDeformers prepared_;
};

class LatticeMethod final : public ReconstructionMethod {
 public:
  std::string name() const override { return "lattice"; }
  MethodOutput deform(const ReconstructionProblem& p, const ReconstructOptions& o) override {
    LatticeOptions lo = o.lattice;
    lo.arap.backend = o.solver;
    lo.arap.num_threads = o.num_threads;
    lo.snap_solver = o.solver;
    const Lattice L = build_lattice(p.patch, p.thin_plate, p.thin_plate_uv, lo);
    const std::vector<int> tails =
        tail_anchors(p.patch, p.thin_plate, p.smooth, o.tail_anchor_fraction);
    const LatticeResult r = deform_lattice(L, p.patch, p.fitted, p.smooth, lo, tails);
    MethodOutput out;
    out.positions = r.positions;
    out.iterations = r.arap.iterations;
    out.converged = r.arap.converged;
    out.energy = r.arap.energy;
    out.relative_residual = r.arap.max_relative_residual;
    out.seconds_precompute = L.seconds_decimate + L.seconds_skin;
    out.seconds_solve = r.seconds_arap + r.seconds_reconstruct + r.seconds_snap;
    const double diag = bounding_box_diagonal(p.patch);
    out.metrics["lattice_vertices"] = static_cast<double>(L.coarse.n_vertices());
    out.metrics["lattice_faces"] = static_cast<double>(L.coarse.n_faces());
    out.metrics["lattice_constrained"] = r.constrained_lattice_vertices;
    out.metrics["tail_anchors"] = static_cast<double>(tails.size());
    out.metrics["snapped_outside"] = L.snapped_outside;
    out.metrics["max_snap_over_diagonal"] = diag > 0 ? r.max_snap / diag : 0.0;
    out.metrics["max_snap_residual_over_diagonal"] = diag > 0 ? r.max_snap_residual / diag : 0.0;
    out.metrics["seconds_decimate"] = L.seconds_decimate;
    out.metrics["seconds_skin"] = L.seconds_skin;
    out.metrics["seconds_lattice_arap"] = r.seconds_arap;
    out.metrics["seconds_skin_reconstruct"] = r.seconds_reconstruct;
    out.metrics["seconds_snap"] = r.seconds_snap;
    if (!r.arap.converged)
      out.warnings.push_back("lattice ARAP stopped after " + std::to_string(r.arap.iterations) +
                             " iterations without reaching the tolerance");
    return out;
  }
};

// ---- registry ------------------------------------------------------------------

using MethodRegistry = solvers::Registry<ReconstructionMethod, std::string>;

// The built-in methods, added exactly as a user's are, on first use.
MethodRegistry& registry() {
  static MethodRegistry* r = [] {
    auto* reg = new MethodRegistry;  // never destroyed: usable from other statics' destructors
    reg->add("arap", [] { return std::make_unique<ArapMethod>(); },
             "ARAP local-global (spokes and rims), transported-detail initial guess", true);
    reg->add("biharmonic", [] { return std::make_unique<BiharmonicMethod>(); },
             "biharmonic deformation (paper fig. 14c)", true);
    reg->add("lattice", [] { return std::make_unique<LatticeMethod>(); },
             "ARAP on a decimated thin-plate lattice, patch skinned to it", true);
    return reg;
  }();
  return *r;
}

std::string rethrow_prefix() { return "reconstruct: "; }

template <typename Fn>
auto in_stage(Fn&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const InvalidInput& e) {
    throw InvalidInput(rethrow_prefix() + e.what());
  } catch (const TopologyError& e) {
    throw TopologyError(rethrow_prefix() + e.what());
  } catch (const SolverError& e) {
    throw SolverError(rethrow_prefix() + e.what());
  }
}

}  // namespace

bool register_reconstruction_method(const std::string& name, ReconstructionFactory factory,
                                    const std::string& description) {
  if (name.empty() || !factory)
    throw InvalidInput("reconstruct: a method needs a non-empty name and a factory");
  MethodRegistry& r = registry();
  if (r.is_builtin(name))
    throw InvalidInput("reconstruct: '" + name + "' is a built-in method");
  return r.add(name, std::move(factory), description);
}

bool unregister_reconstruction_method(const std::string& name) {
  MethodRegistry& r = registry();
  if (r.is_builtin(name))
    throw InvalidInput("reconstruct: '" + name + "' is a built-in method");
  return r.remove(name);
}

std::vector<std::string> reconstruction_method_names() { return registry().names(); }

bool has_reconstruction_method(const std::string& name) { return registry().contains(name); }

std::string reconstruction_method_description(const std::string& name) {
  return registry().info(name).value_or(std::string());
}

std::unique_ptr<ReconstructionMethod> make_reconstruction_method(const std::string& name) {
  MethodRegistry& r = registry();
  if (!r.contains(name))
    throw InvalidInput("unknown reconstruction method '" + name + "' (known: " +
                       r.joined_names() + ")");
  auto m = r.make(name);
  if (!m) throw InvalidInput("the factory of method '" + name + "' returned nothing");
  return m;
}

int count_flipped_faces(const Eigen::Ref<const MatX3>& X, const Eigen::Ref<const MatX3>& Y,
                        const Eigen::Ref<const MatX3i>& F, const std::vector<std::uint8_t>* mask) {
  int flipped = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (mask && !((*mask)[F(f, 0)] && (*mask)[F(f, 1)] && (*mask)[F(f, 2)])) continue;
    auto normal = [&](const Eigen::Ref<const MatX3>& V) {
      const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
      return Eigen::Vector3d((b - a).cross(c - a));
    };
    const Eigen::Vector3d nx = normal(X), ny = normal(Y);
    if (ny.squaredNorm() == 0.0) continue;  // no reference orientation
    if (nx.squaredNorm() == 0.0 || nx.dot(ny) <= 0.0) ++flipped;
  }
  return flipped;
}

BlendReport blend_boundary(const Mesh& patch, const Eigen::Ref<const MatX3>& fitted,
                           MatX3& positions, const std::vector<int>& smooth,
                           const std::vector<FeatureComponent>* components, BoundaryBlend mode,
                           double width_fraction) {
  (void)smooth;
  BlendReport rep;
  if (!(width_fraction > 0.0) || !std::isfinite(width_fraction))
    throw InvalidInput("blend_width must be finite and > 0, got " + std::to_string(width_fraction));
  rep.width = width_fraction * bounding_box_diagonal(patch);
  const auto n = static_cast<Eigen::Index>(patch.n_vertices());
  std::vector<std::uint8_t> fade(static_cast<size_t>(n), 0);
  std::vector<int> candidates;  // components considered
  if (mode == BoundaryBlend::Off) {
    rep.reason = "off";
    return rep;
  }
  if (mode == BoundaryBlend::On) {
    rep.reason = "requested";
    std::fill(fade.begin(), fade.end(), 1);
    if (components)
      for (size_t c = 0; c < components->size(); ++c) candidates.push_back(static_cast<int>(c));
  } else {
    if (components)
      for (size_t c = 0; c < components->size(); ++c)
        if ((*components)[c].touches_boundary) {
          candidates.push_back(static_cast<int>(c));
          for (int v : (*components)[c].vertices) fade[static_cast<size_t>(v)] = 1;
        }
    if (candidates.empty()) {
      rep.reason = components ? "no feature touches the boundary" : "no segmentation given";
      return rep;
    }
    rep.reason = "features touch the boundary";
  }
  std::vector<int> boundary;
  for (const auto& loop : boundary_loops(patch)) boundary.insert(boundary.end(), loop.begin(), loop.end());
  if (boundary.empty()) {
    rep.reason += " (closed patch: nothing to blend)";
    return rep;
  }
  rep.applied = true;
  const std::vector<double> dist = edge_geodesic_distance(patch, boundary, 0.0);
  std::vector<std::uint8_t> touched(static_cast<size_t>(n), 0);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!fade[static_cast<size_t>(i)]) continue;
    const double d = dist[static_cast<size_t>(i)];
    if (!(d < rep.width)) continue;
    const double t = std::max(0.0, d / rep.width);
    const double s = t * t * (3.0 - 2.0 * t);
    const Eigen::RowVector3d D = positions.row(i) - fitted.row(i);
    if (D.squaredNorm() == 0.0) continue;
    rep.max_removed = std::max(rep.max_removed, (1.0 - s) * D.norm());
    positions.row(i) = fitted.row(i) + s * D;
    ++rep.band_vertices;
    touched[static_cast<size_t>(i)] = 1;
  }
  if (components)
    for (int c : candidates) {
      const auto& vs = (*components)[static_cast<size_t>(c)].vertices;
      if (std::any_of(vs.begin(), vs.end(), [&](int v) { return touched[static_cast<size_t>(v)]; }))
        rep.faded_components.push_back(c);
    }
  return rep;
}

namespace {

/// Sorted copy of the smooth set; InvalidInput when empty, repeated or out of
/// range.
std::vector<int> checked_smooth(const std::vector<int>& smooth_in, Eigen::Index n) {
  std::vector<int> smooth = smooth_in;
  std::sort(smooth.begin(), smooth.end());
  if (smooth.empty()) throw InvalidInput("the smooth set is empty (nothing to constrain)");
  if (std::adjacent_find(smooth.begin(), smooth.end()) != smooth.end())
    throw InvalidInput("the smooth set repeats a vertex");
  if (smooth.front() < 0 || smooth.back() >= n)
    throw InvalidInput("a smooth vertex is out of range [0, " + std::to_string(n) + ")");
  return smooth;
}

}  // namespace

std::unique_ptr<ReconstructionMethod> prepare_reconstruction(const Mesh& patch,
                                                             const Mesh& thin_plate,
                                                             const std::vector<int>& smooth_in,
                                                             const ReconstructOptions& options) {
  return in_stage([&] {
    const auto n = static_cast<Eigen::Index>(patch.n_vertices());
    if (n == 0) throw InvalidInput("the patch is empty");
    if (static_cast<Eigen::Index>(thin_plate.n_vertices()) != n)
      throw InvalidInput("the thin-plate has " + std::to_string(thin_plate.n_vertices()) +
                         " vertices, the patch " + std::to_string(n));
    const std::vector<int> smooth = checked_smooth(smooth_in, n);
    auto method = make_reconstruction_method(options.method);
    method->prepare({patch, thin_plate, smooth}, options);
    return method;
  });
}

ReconstructResult reconstruct(const Mesh& patch, const Mesh& thin_plate,
                              const Eigen::Ref<const MatX3>& fitted_in,
                              const std::vector<int>& smooth_in, const ReconstructOptions& options,
                              const std::vector<FeatureComponent>* components,
                              const MatX2& thin_plate_uv, ReconstructionMethod* prepared) {
  return in_stage([&] {
    const Timer t_total;
    const auto n = static_cast<Eigen::Index>(patch.n_vertices());
    if (n == 0) throw InvalidInput("the patch is empty");
    if (static_cast<Eigen::Index>(thin_plate.n_vertices()) != n)
      throw InvalidInput("the thin-plate has " + std::to_string(thin_plate.n_vertices()) +
                         " vertices, the patch " + std::to_string(n));
    if (fitted_in.rows() != n)
      throw InvalidInput("the fitted thin-plate has " + std::to_string(fitted_in.rows()) +
                         " rows, the patch " + std::to_string(n) + " vertices");
    if (!fitted_in.allFinite()) throw InvalidInput("the fitted thin-plate has non-finite positions");
    if (thin_plate_uv.size() != 0 && thin_plate_uv.rows() != n)
      throw InvalidInput("the thin-plate UV map has " + std::to_string(thin_plate_uv.rows()) +
                         " rows, expected " + std::to_string(n));
    if (!(options.blend_width > 0.0) || !std::isfinite(options.blend_width))
      throw InvalidInput("blend_width must be finite and > 0");
    const std::vector<int> smooth = checked_smooth(smooth_in, n);
    std::vector<std::uint8_t> is_smooth(static_cast<size_t>(n), 0);
    for (int i : smooth) is_smooth[static_cast<size_t>(i)] = 1;
    std::vector<int> feature;
    for (Eigen::Index i = 0; i < n; ++i)
      if (!is_smooth[static_cast<size_t>(i)]) feature.push_back(static_cast<int>(i));
    const MatX3 fitted = fitted_in;

    std::unique_ptr<ReconstructionMethod> own;
    ReconstructionMethod* method = prepared;
    if (method == nullptr) {
      own = make_reconstruction_method(options.method);
      method = own.get();
    } else if (method->name() != options.method) {
      throw InvalidInput("the prepared method is '" + method->name() + "', the options ask for '" +
                         options.method + "'");
    }
    const ReconstructionProblem problem{patch, thin_plate, fitted, smooth, feature, thin_plate_uv};
    MethodOutput out = method->deform(problem, options);
    if (out.positions.rows() != n)
      throw InvalidInput("method '" + options.method + "' returned " +
                         std::to_string(out.positions.rows()) + " rows, expected " +
                         std::to_string(n));
    if (!out.positions.allFinite())
      throw InvalidInput("method '" + options.method + "' produced non-finite positions");

    ReconstructResult r;
    r.method = options.method;
    r.positions = std::move(out.positions);
    for (int i : smooth) r.positions.row(i) = fitted.row(i);
    r.iterations = out.iterations;
    r.converged = out.converged;
    r.energy = std::move(out.energy);
    r.relative_residual = out.relative_residual;
    r.metrics = std::move(out.metrics);
    r.warnings = std::move(out.warnings);
    r.seconds_precompute = out.seconds_precompute;
    r.seconds_solve = out.seconds_solve;

    const Timer t0;
    r.blend = blend_boundary(patch, fitted, r.positions, smooth, components, options.blend,
                             options.blend_width);
    r.seconds_blend = t0.seconds();

    const MatX3i F = faces(patch);
    r.flipped_faces = count_flipped_faces(r.positions, fitted, F);
    r.flipped_smooth_faces = count_flipped_faces(r.positions, fitted, F, &is_smooth);
    const double diag = bounding_box_diagonal(patch);
    for (int i : feature)
      r.max_detail = std::max(r.max_detail, (r.positions.row(i) - fitted.row(i)).norm());
    if (diag > 0) r.max_detail /= diag;
    r.mesh = with_points(patch, r.positions);
    r.seconds_total = t_total.seconds();
    return r;
  });
}

}  // namespace blend
