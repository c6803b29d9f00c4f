#pragma once
// Stage 8 of the pipeline: feature reconstruction (paper §3.3, eq. 17,
// figures 13–14; DESIGN.md §1 stage 8).
//
//   T_rec: (P, 𝒫′, I_smooth) ↦ P′   with p′_i = 𝒫′_i for every i ∈ I_smooth.
//
// P is the patch (rest positions and faces F_P), 𝒫 its thin-plate (same
// connectivity), 𝒫′ the thin-plate fitted onto the base (FitResult::fitted:
// same vertex numbering; its faces may be reversed, only its positions are
// read). The smooth rows of the result are copied from 𝒫′ bit for bit, for
// every method (the stage enforces it after the method ran).
//
// Methods are chosen by name from a registry:
//   "arap"        ARAP (solvers/deform/arap.h, spokes and rims by default) of P with
//                 the smooth vertices on 𝒫′; initial guess the detail
//                 carried in the thin-plate's frames
//                 (ReconstructOptions::arap_initial_guess).
//   "biharmonic"  Δ²d = 0 on the features, d = 𝒫′ − P on I_smooth
//                 (solvers/deform/biharmonic.h): the paper's comparison (fig. 14c).
//   "lattice"     the coarse skinning lattice (libblend/pipeline/lattice.h).
//   (plus any name added with register_reconstruction_method, e.g.
//   "laplacian-coords" from examples/laplacian_coords_method.cpp.)
//
// Adding a method: derive from ReconstructionMethod, implement name() and
// deform(), and register a factory once, from code the program runs (an
// explicit call survives static linking; a static initializer in an
// unreferenced object file of a static library does not):
//
//   class MyMethod : public blend::ReconstructionMethod { ... };
//   void register_my_methods() {   // called from main()
//     blend::register_reconstruction_method(
//         "my-method", [] { return std::make_unique<MyMethod>(); }, "one line");
//   }
//
// `blend transfer --method my-method`, the report and bench/transfer_bench
// (BLEND_BENCH_METHODS) then use it; the pipeline is not touched. Method
// parameters without a field here go through ReconstructOptions::parameters
// (`blend transfer --param name=value`).
//
// Boundary blending (the paper's figure 21 problem): the
// detail D_i = P′_i − 𝒫′_i (the reconstructed offset from the fitted
// thin-plate, in the deformed local frame) is faded to zero near the patch
// boundary, P′_i ← 𝒫′_i + s(t_i) D_i with t_i = dist_i / width,
// s(t) = 3t² − 2t³ for t < 1 (1 beyond), dist_i the edge-path distance of
// P_i from the patch boundary and width = blend_width × P's bounding-box
// diagonal. BoundaryBlend::Auto fades the feature components that touch the
// boundary (segmentation reports them) and leaves the others; On fades every
// vertex in the band; Off never fades. BlendReport lists the faded
// components.
//
// Errors (every message prefixed "reconstruct: "): InvalidInput (sizes that
// disagree, an empty/out-of-range/repeated I_smooth, an unknown method —
// listing the registered ones —, invalid options, a method that returns
// non-finite or wrongly sized positions), SolverError (a factorization or
// solve failed inside the method). Non-convergence is reported
// (ReconstructResult::converged), never thrown.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "libblend/pipeline/lattice.h"
#include "libblend/pipeline/mapping.h"
#include "libblend/core/mesh.h"
#include "solvers/deform/arap.h"
#include "solvers/deform/biharmonic.h"

namespace blend {

struct FeatureComponent;

enum class BoundaryBlend {
  Off,   ///< never fade
  Auto,  ///< fade the feature components that touch the patch boundary
  On,    ///< fade every vertex within the band
};

enum class ArapInitialGuess {
  Biharmonic,  ///< the biharmonic reconstruction (one more factorization)
  Fitted,      ///< 𝒫′ (the fitted thin-plate)
  Rest,        ///< P itself
  /// P's detail carried in the thin-plate's local frames onto 𝒫′ (default)
  /// (transported_detail of detail_frames.h, every vertex): upright and at
  /// its height wherever 𝒫′ bends, O(#V) with no linear solve.
  Detail,
};

struct ReconstructOptions {
  /// Registered method name (reconstruction_method_names()).
  std::string method = "arap";
  /// Linear solver backend for every system of the built-in methods
  /// (overrides the backend fields of arap / biharmonic / lattice).
  std::string solver = "cholmod";
  /// Threads of the ARAP local step and the lattice skinning (0: hardware
  /// concurrency, capped at 8). Results do not depend on it.
  int num_threads = 0;
  /// ARAP iterations: Anderson-accelerated (history 5) by default, which
  /// reaches the tolerance in a fraction of the plain iterations on large
  /// patches (docs/deformation.md); anderson = 0 gives the plain method.
  solvers::ArapOptions arap{.tolerance = 1e-6, .max_iterations = 200, .anderson = 5};
  /// Detail by default: nearer the minimum than the biharmonic result (fewer
  /// iterations to the tolerance) and without its factorization
  /// (docs/performance.md, time to answer).
  ArapInitialGuess arap_initial_guess = ArapInitialGuess::Detail;
  /// ARAP holds each feature's tail at the detail carried in the fitted
  /// thin-plate's local frames: the feature vertices whose height above 𝒫 is
  /// at most this fraction (in [0, 1)) of the peak they climb to
  /// (libblend/pipeline/detail_frames.h). 0 gives the paper's ARAP (only the
  /// smooth vertices held).
  double tail_anchor_fraction = 0.8;
  solvers::BiharmonicOptions biharmonic{};
  LatticeOptions lattice{};
  /// Free-form numeric parameters for methods without a field here.
  std::map<std::string, double> parameters;
  BoundaryBlend blend = BoundaryBlend::Auto;
  /// Band width relative to P's bounding-box diagonal, > 0.
  double blend_width = 0.05;
};

/// What the stage gives a method. All references stay valid during deform().
struct ReconstructionProblem {
  const Mesh& patch;               ///< P (rest positions, faces F_P)
  const Mesh& thin_plate;          ///< 𝒫 (P's connectivity)
  const MatX3& fitted;             ///< 𝒫′ positions, n×3
  const std::vector<int>& smooth;  ///< I_smooth, sorted, unique
  const std::vector<int>& feature; ///< the complement, sorted
  /// 𝒫's UV map (n×2, FitResult::patch_uv.uv) or empty (then methods that
  /// need one compute it).
  const MatX2& thin_plate_uv;
};

/// What a method returns. Only `positions` is required.
struct MethodOutput {
  MatX3 positions;             ///< P′, n×3, finite (smooth rows are overwritten by 𝒫′)
  int iterations = 0;          ///< iterations of its nonlinear solver (0: direct)
  bool converged = true;
  std::vector<double> energy;  ///< per iteration, if it has one
  double relative_residual = 0.0;  ///< largest linear-solve residual it measured
  double seconds_precompute = 0.0, seconds_solve = 0.0;
  /// Method-specific numbers for the report (name → value; non-finite
  /// values are reported as null).
  std::map<std::string, double> metrics;
  std::vector<std::string> warnings;
};

/// What a method may precompute before 𝒫′ is known: everything here is
/// available once the thin-plate exists, before the fit.
struct ReconstructionSetup {
  const Mesh& patch;               ///< P
  const Mesh& thin_plate;          ///< 𝒫
  const std::vector<int>& smooth;  ///< I_smooth, sorted, unique
};

/// Interface of a reconstruction method.
class ReconstructionMethod {
 public:
  virtual ~ReconstructionMethod() = default;
  virtual std::string name() const = 0;
  /// Optional: work that needs only P, 𝒫 and I_smooth (typically the
  /// factorizations of the constrained systems), so that one prepared method
  /// serves any number of fitted targets (prepare_reconstruction(), then
  /// reconstruct(…, prepared)). deform() must give the same result
  /// whether or not prepare() was called; it is called with the same
  /// options and the same meshes and smooth set (a method may check this and
  /// recompute otherwise). Default: nothing.
  virtual void prepare(const ReconstructionSetup& setup, const ReconstructOptions& options) {
    (void)setup;
    (void)options;
  }
  /// Computes P′ for the problem. May throw InvalidInput / SolverError (the
  /// stage prefixes the message).
  virtual MethodOutput deform(const ReconstructionProblem& problem,
                              const ReconstructOptions& options) = 0;
};

using ReconstructionFactory = std::function<std::unique_ptr<ReconstructionMethod>()>;

/// Adds a method under `name` (non-empty), through the same registry
/// (solvers/common/registry.h) and the same rules as the linear solver
/// backends: registering a user name again replaces it (returns false; true
/// for a new name); a built-in name ("arap", "biharmonic", "lattice") is
/// refused with InvalidInput. Thread-safe. From a static library, call it
/// from code the program runs (a linker drops unreferenced object files,
/// static initializers included; examples/laplacian_coords_method.h).
bool register_reconstruction_method(const std::string& name, ReconstructionFactory factory,
                                    const std::string& description = "");
/// Removes a user-registered method; false when it was not registered.
/// InvalidInput for a built-in name.
bool unregister_reconstruction_method(const std::string& name);
/// Registered names in registration order, the built-ins first.
std::vector<std::string> reconstruction_method_names();
/// True when `name` is registered.
bool has_reconstruction_method(const std::string& name);
/// One-line description given at registration ("" if none).
std::string reconstruction_method_description(const std::string& name);
/// Creates a method; InvalidInput listing the names for an unknown one.
std::unique_ptr<ReconstructionMethod> make_reconstruction_method(const std::string& name);

struct BlendReport {
  bool applied = false;
  std::string reason;            ///< "off", "requested", "features touch the boundary", "no feature touches the boundary"
  double width = 0.0;            ///< absolute band width
  int band_vertices = 0;         ///< vertices whose detail was scaled (s < 1)
  std::vector<int> faded_components;  ///< segmentation component ids faded
  double max_removed = 0.0;      ///< largest ‖(1 − s) D_i‖ (how much detail was removed)
};

struct ReconstructResult {
  MatX3 positions;  ///< P′ (n×3)
  Mesh mesh;        ///< P's connectivity with P′
  std::string method;
  int iterations = 0;
  bool converged = true;
  std::vector<double> energy;
  double relative_residual = 0.0;
  std::map<std::string, double> metrics;
  std::vector<std::string> warnings;
  /// Faces of P′ whose normal opposes 𝒫′'s (same faces F_P): all faces, and
  /// faces with three smooth vertices.
  int flipped_faces = 0;
  int flipped_smooth_faces = 0;
  /// max ‖P′_i − 𝒫′_i‖ over the features, relative to P's bbox diagonal.
  double max_detail = 0.0;
  BlendReport blend;
  double seconds_precompute = 0.0, seconds_solve = 0.0, seconds_blend = 0.0, seconds_total = 0.0;
};

/// Runs the stage (see the header comment). `components` (optional, e.g.
/// SegmentResult::components) drives BoundaryBlend::Auto and names the
/// faded components; without it Auto does nothing.
/// `prepared` (optional): a method made by prepare_reconstruction() for the
/// same patch, thin-plate, smooth set and options; it is used instead of a
/// fresh one (and left prepared).
ReconstructResult reconstruct(const Mesh& patch, const Mesh& thin_plate,
                              const Eigen::Ref<const MatX3>& fitted,
                              const std::vector<int>& smooth, const ReconstructOptions& options = {},
                              const std::vector<FeatureComponent>* components = nullptr,
                              const MatX2& thin_plate_uv = MatX2(),
                              ReconstructionMethod* prepared = nullptr);

/// Makes options.method and runs its prepare() (see ReconstructionMethod).
/// Throws like reconstruct() (messages prefixed "reconstruct: ") for an
/// unknown method, an invalid smooth set or a failed factorization.
std::unique_ptr<ReconstructionMethod> prepare_reconstruction(const Mesh& patch,
                                                             const Mesh& thin_plate,
                                                             const std::vector<int>& smooth,
                                                             const ReconstructOptions& options = {});

/// Fades the detail of `positions` relative to `fitted` near the boundary
/// of `patch` (the stage's blending step, exposed for reuse). Returns the
/// report; `positions` is modified in place.
BlendReport blend_boundary(const Mesh& patch, const Eigen::Ref<const MatX3>& fitted,
                           MatX3& positions, const std::vector<int>& smooth,
                           const std::vector<FeatureComponent>* components, BoundaryBlend mode,
                           double width_fraction);

/// Faces (of faces F) whose normal in X opposes the normal in Y; degenerate
/// faces in either count as flipped. `mask` (optional, per vertex) restricts
/// the count to faces whose three vertices have mask != 0.
int count_flipped_faces(const Eigen::Ref<const MatX3>& X, const Eigen::Ref<const MatX3>& Y,
                        const Eigen::Ref<const MatX3i>& F,
                        const std::vector<std::uint8_t>* mask = nullptr);

}  // namespace blend
