#include "libblend/pipeline/transfer.h"

#include <chrono>
#include <future>
#include <utility>

#include "libblend/core/errors.h"
#include "libblend/core/validate.h"
#include "solvers/common/timer.h"

namespace blend {

namespace {

// Runs fn; a library error it throws is thrown again with its message
// passed through `edit`, keeping its type (CannotFit with its size).
template <typename Fn, typename Edit>
auto rewording(Fn&& fn, Edit&& edit) -> decltype(fn()) {
  try {
    return fn();
  } catch (const CannotFit& e) {
    throw CannotFit(edit(e.what()), e.largest_size());
  } catch (const InvalidInput& e) {
    throw InvalidInput(edit(e.what()));
  } catch (const TopologyError& e) {
    throw TopologyError(edit(e.what()));
  } catch (const SolverError& e) {
    throw SolverError(edit(e.what()));
  }
}

// Re-throws with the stage name in front (type kept), unless the message
// already names a stage (the fit and reconstruct stages prefix their own).
template <typename Fn>
auto in_stage(const std::string& stage, Fn&& fn) -> decltype(fn()) {
  return rewording(std::forward<Fn>(fn), [&](const char* what) {
    const std::string w = what;
    return w.rfind(stage + ":", 0) == 0 ? w : stage + ": " + w;
  });
}

// Stages 2–7 (segment, thin-plate, fit) into p (validated options, patch
// checked); `after_thin_plate` (may be empty) runs before the fit.
void prepare_stages(PreparedTransfer& p, const Mesh& patch, const Mesh& base,
                    std::vector<Reference> references,
                    const std::function<void(const std::string&)>& say,
                    const std::function<void()>& after_thin_plate) {
  const TransferOptions& o = p.options;
  Timer t0;
  say("segment: " + std::to_string(patch.n_vertices()) + " patch vertices");
  t0.restart();
  p.segmentation = in_stage("segment", [&] { return segment(patch, o.segment); });
  p.seconds.segment = t0.seconds();
  for (const auto& w : p.segmentation.warnings) p.warnings.push_back("segment: " + w);
  say("segment: " + std::to_string(p.segmentation.feature.size()) + " feature vertices in " +
      std::to_string(p.segmentation.components.size()) + " components (" +
      std::to_string(p.seconds.segment) + " s)");

  t0.restart();
  p.thin_plate =
      in_stage("thinplate", [&] { return thin_plate(patch, p.segmentation, o.thin_plate); });
  p.seconds.thin_plate = t0.seconds();
  for (const auto& w : p.thin_plate.warnings) p.warnings.push_back("thinplate: " + w);
  say("thinplate: relative residual " + std::to_string(p.thin_plate.diagnostics.relative_residual) +
      " (" + std::to_string(p.seconds.thin_plate) + " s)");

  if (after_thin_plate) after_thin_plate();
  say("fit: placement, region, parameterize, align, map");
  t0.restart();
  // fit_thin_plate prefixes its own stages ("base:", "placement:", ...).
  p.fit = fit_thin_plate(p.thin_plate.mesh, base, std::move(references), o.fit);
  p.seconds.fit = t0.seconds();
  p.seconds.fit_stages = p.fit.seconds;
  for (const auto& w : p.fit.warnings) p.warnings.push_back("fit: " + w);
  say("fit: " + std::to_string(p.fit.region.mesh.n_vertices()) + " region vertices, " +
      std::to_string(p.fit.region_growths) + " growths (" + std::to_string(p.seconds.fit) + " s)");
}

// Stages 1–7 into p (see prepare_transfer).
void prepare_into(PreparedTransfer& p, const Mesh& patch, const Mesh& base,
                  std::vector<Reference> references, const TransferOptions& options,
                  const std::function<void()>& after_thin_plate) {
  const Timer t_total;
  validate(options);
  p.patch = &patch;
  p.options = resolve(options);
  const TransferOptions& o = p.options;
  auto say = [&](const std::string& line) {
    if (o.progress) o.progress(line);
  };

  Timer t0;
  in_stage("patch", [&] { require_valid(validate(patch), "patch"); });
  p.seconds.validate = t0.seconds();

  // The patch's own gate first: a patch that is no height field is named
  // in any error of a later stage too (it is the likely cause).
  const GateResult height_field = height_field_gate(patch, o.quality);
  const bool folded = o.quality.enabled && !height_field.passed;
  rewording([&] { prepare_stages(p, patch, base, std::move(references), say, after_thin_plate); },
            [&](const char* what) {
              return folded ? std::string(what) + "; note: " + height_field.message
                            : std::string(what);
            });
  if (o.quality.enabled) {
    p.gates = {height_field};
    for (auto& g : stage_gates(patch, p, o.quality)) p.gates.push_back(std::move(g));
  }
  for (const auto& g : p.gates)
    if (!g.passed) p.warnings.push_back("quality: " + g.name + ": " + g.message);
  p.seconds.prepare = t_total.seconds();
}

}  // namespace

PreparedTransfer prepare_transfer(const Mesh& patch, const Mesh& base,
                                  std::vector<Reference> references,
                                  const TransferOptions& options) {
  PreparedTransfer p;
  prepare_into(p, patch, base, std::move(references), options, {});
  return p;
}

namespace {

/// A reconstruction method prepared on a thread of its own, and the seconds
/// its prepare() took.
using PendingMethod = std::future<std::pair<std::unique_ptr<ReconstructionMethod>, double>>;

// Stage 8 on a preparation whose parts are moved into the result. `pending`
// (may be null or empty): the method, prepared for this very p while the
// fit ran.
TransferResult reconstruct_from(PreparedTransfer& p, const ReconstructOptions& options,
                                PendingMethod* pending = nullptr) {
  const Timer t_start;
  if (p.patch == nullptr) throw InvalidInput("reconstruct: the preparation has no patch");
  TransferOptions t = p.options;
  t.reconstruct = options;
  validate(t);
  t = resolve(t);
  const Mesh& patch = *p.patch;
  TransferResult r;
  r.seconds = p.seconds;
  r.warnings = std::move(p.warnings);
  r.gates = std::move(p.gates);
  if (t.progress) t.progress("reconstruct: method " + t.reconstruct.method);
  const Timer t0;
  // The method's preparation (it needs only P, 𝒫 and I_smooth), timed
  // apart; transfer() runs it beside the fit (docs/transfer.md).
  std::unique_ptr<ReconstructionMethod> prepared;
  if (pending != nullptr && pending->valid()) {
    auto [method, seconds] = pending->get();
    prepared = std::move(method);
    r.seconds.reconstruct_prepare = seconds;
  } else {
    prepared =
        prepare_reconstruction(patch, p.thin_plate.mesh, p.segmentation.smooth, t.reconstruct);
    r.seconds.reconstruct_prepare = t0.seconds();
  }
  r.reconstruction = reconstruct(patch, p.thin_plate.mesh, points(p.fit.fitted),
                                 p.segmentation.smooth, t.reconstruct, &p.segmentation.components,
                                 p.fit.patch_uv.uv, prepared.get());
  r.seconds.reconstruct = t0.seconds();
  for (const auto& w : r.reconstruction.warnings) r.warnings.push_back("reconstruct: " + w);
  if (t.progress)
    t.progress("reconstruct: " + std::to_string(r.reconstruction.iterations) + " iterations, " +
               std::to_string(r.reconstruction.flipped_smooth_faces) + " flipped smooth faces (" +
               std::to_string(r.seconds.reconstruct) + " s)");
  r.blended = r.reconstruction.mesh;
  r.segmentation = std::move(p.segmentation);
  r.thin_plate = std::move(p.thin_plate);
  r.fit = std::move(p.fit);
  r.seconds.total = r.seconds.prepare + t_start.seconds();
  return r;
}

}  // namespace

bool TransferResult::gates_failed() const {
  for (const auto& g : gates)
    if (!g.passed) return true;
  return false;
}

TransferResult reconstruct(const PreparedTransfer& prepared, const ReconstructOptions& options) {
  PreparedTransfer p = prepared;
  return reconstruct_from(p, options);
}

TransferResult reconstruct(const PreparedTransfer& prepared, const ReconstructOptions& options,
                           std::function<void(const std::string&)> progress) {
  PreparedTransfer p = prepared;
  p.options.progress = std::move(progress);
  return reconstruct_from(p, options);
}

TransferResult reconstruct(const PreparedTransfer& prepared, const std::string& method) {
  ReconstructOptions o = prepared.options.reconstruct;
  o.method = method;
  PreparedTransfer p = prepared;
  return reconstruct_from(p, o);
}

TransferResult transfer(const Mesh& patch, const Mesh& base, std::vector<Reference> references,
                        const TransferOptions& options) {
  // The method's preparation needs the segmentation and the thin-plate, not
  // the fit: it runs on a thread of its own beside the fit. p stays in
  // place (the prepared method refers to its thin-plate) and outlives the
  // thread; an error of the fit comes first, the preparation's own when
  // the reconstruction would start.
  PreparedTransfer p;
  PendingMethod pending;
  prepare_into(p, patch, base, std::move(references), options, [&] {
    pending = std::async(std::launch::async, [&p, &patch] {
      const Timer t;
      TransferOptions t_options = resolve(p.options);
      auto method = prepare_reconstruction(patch, p.thin_plate.mesh, p.segmentation.smooth,
                                           t_options.reconstruct);
      return std::make_pair(std::move(method), t.seconds());
    });
  });
  const ReconstructOptions o = p.options.reconstruct;
  return reconstruct_from(p, o, &pending);
}

}  // namespace blend
