#include "libblend/pipeline/transfer.h"

#include <chrono>

#include "libblend/core/errors.h"
#include "libblend/core/validate.h"

namespace blend {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Re-throws with the stage name in front (type kept), unless the message
// already names a stage (the fit and reconstruct stages prefix their own).
template <typename Fn>
auto in_stage(const std::string& stage, Fn&& fn) -> decltype(fn()) {
  auto prefixed = [&](const char* what) {
    const std::string w = what;
    return w.rfind(stage + ":", 0) == 0 ? w : stage + ": " + w;
  };
  try {
    return fn();
  } catch (const InvalidInput& e) {
    throw InvalidInput(prefixed(e.what()));
  } catch (const TopologyError& e) {
    throw TopologyError(prefixed(e.what()));
  } catch (const SolverError& e) {
    throw SolverError(prefixed(e.what()));
  }
}

}  // namespace

TransferResult transfer(const Mesh& patch, const Mesh& base, std::vector<Reference> references,
                        const TransferOptions& options_in) {
  const auto t_total = Clock::now();
  TransferOptions o = options_in;
  if (!o.solver.empty()) {
    o.segment.solver = o.solver;
    o.segment.refine_solver = o.solver;
    o.thin_plate.solver = o.solver;
    o.fit.parameterize.arap.backend = o.solver;
    o.reconstruct.solver = o.solver;
  }
  if (o.num_threads > 0) {
    o.fit.parameterize.arap.threads = o.num_threads;
    o.reconstruct.num_threads = o.num_threads;
  }
  auto say = [&](const std::string& line) {
    if (o.progress) o.progress(line);
  };
  TransferResult r;

  auto t0 = Clock::now();
  in_stage("patch", [&] { require_valid(validate(patch), "patch"); });
  r.seconds.validate = since(t0);

  say("segment: " + std::to_string(patch.n_vertices()) + " patch vertices");
  t0 = Clock::now();
  r.segmentation = in_stage("segment", [&] { return segment(patch, o.segment); });
  r.seconds.segment = since(t0);
  for (const auto& w : r.segmentation.warnings) r.warnings.push_back("segment: " + w);
  say("segment: " + std::to_string(r.segmentation.feature.size()) + " feature vertices in " +
      std::to_string(r.segmentation.components.size()) + " components (" +
      std::to_string(r.seconds.segment) + " s)");

  t0 = Clock::now();
  r.thin_plate = in_stage("thinplate", [&] { return thin_plate(patch, r.segmentation, o.thin_plate); });
  r.seconds.thin_plate = since(t0);
  for (const auto& w : r.thin_plate.warnings) r.warnings.push_back("thinplate: " + w);
  say("thinplate: relative residual " + std::to_string(r.thin_plate.diagnostics.relative_residual) +
      " (" + std::to_string(r.seconds.thin_plate) + " s)");

  say("fit: placement, region, parameterize, align, map");
  t0 = Clock::now();
  // fit_thin_plate prefixes its own stages ("base:", "placement:", ...).
  r.fit = fit_thin_plate(r.thin_plate.mesh, base, std::move(references), o.fit);
  r.seconds.fit = since(t0);
  r.seconds.fit_stages = r.fit.seconds;
  say("fit: " + std::to_string(r.fit.region.mesh.n_vertices()) + " region vertices, " +
      std::to_string(r.fit.region_growths) + " growths (" + std::to_string(r.seconds.fit) + " s)");

  say("reconstruct: method " + o.reconstruct.method);
  t0 = Clock::now();
  // The method's factorizations (they need only P, 𝒫 and I_smooth), timed
  // apart. Running them on a second thread alongside the fit was measured
  // slower at 1M vertices on 2 cores (docs/transfer.md): both stages are
  // bound by sparse factorizations and solves competing for memory.
  const auto tp = Clock::now();
  auto prepared =
      prepare_reconstruction(patch, r.thin_plate.mesh, r.segmentation.smooth, o.reconstruct);
  r.seconds.reconstruct_prepare = since(tp);
  r.reconstruction = reconstruct(patch, r.thin_plate.mesh, points(r.fit.fitted), r.segmentation.smooth,
                                 o.reconstruct, &r.segmentation.components, r.fit.patch_uv.uv,
                                 prepared.get());
  r.seconds.reconstruct = since(t0);
  for (const auto& w : r.reconstruction.warnings) r.warnings.push_back("reconstruct: " + w);
  say("reconstruct: " + std::to_string(r.reconstruction.iterations) + " iterations, " +
      std::to_string(r.reconstruction.flipped_smooth_faces) + " flipped smooth faces (" +
      std::to_string(r.seconds.reconstruct) + " s)");

  r.blended = r.reconstruction.mesh;
  r.seconds.total = since(t_total);
  return r;
}

}  // namespace blend
