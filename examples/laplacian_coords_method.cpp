// Example of a pluggable reconstruction method (how-to in docs/transfer.md): plain Laplacian coordinates (Lipman et al. 2004,
// Sorkine et al. 2004, without the rotation fit).
//
// The differential coordinates δ = L P of the patch (cotangent Laplacian of
// P, negative semi-definite) are kept on the feature vertices while the
// smooth vertices are placed on 𝒫′:
//
//     (L x)_f = s · δ_f,  x_s = 𝒫′_s   ⇔   K_ff x_f = L_fs x_s − s · δ_f,  K = −L,
//
// one sparse SPD solve with the stage's linear solver. s is the method
// parameter "detail_scale" (default 1; `blend transfer --param
// detail_scale=0.5`). δ is not rotated, so the method reproduces
// translations exactly but tilts features when the base turns them (the
// classic weakness ARAP fixes) — it is here as a template, not a rival.
//
// Registered as "laplacian-coords" by register_laplacian_coords_method()
// (examples/laplacian_coords_method.h). The call is explicit rather than a
// static initializer: a linker drops an object file of a static library that
// nothing references, and its initializer with it. The blend program calls it
// at start-up, so `blend transfer --method laplacian-coords`, the report and
// the benchmarks offer the method.
#include <chrono>
#include <cmath>
#include <memory>

#include "examples/laplacian_coords_method.h"
#include "libblend/core/errors.h"
#include "libblend/pipeline/reconstruct.h"
#include "solvers/common/cotan.h"
#include "solvers/common/timer.h"
#include "solvers/linear/linear_solver.h"

namespace {

class LaplacianCoordsMethod final : public blend::ReconstructionMethod {
 public:
  std::string name() const override { return "laplacian-coords"; }

  blend::MethodOutput deform(const blend::ReconstructionProblem& p,
                             const blend::ReconstructOptions& o) override {
    const blend::Timer t0;
    double scale = 1.0;
    if (auto it = o.parameters.find("detail_scale"); it != o.parameters.end()) scale = it->second;
    if (!std::isfinite(scale))
      throw blend::InvalidInput("laplacian-coords: detail_scale must be finite");
    const blend::MatX3 P = blend::points(p.patch);
    const blend::MatX3i F = blend::faces(p.patch);
    const Eigen::SparseMatrix<double> L = blend::solvers::cotan_laplacian(P, F);
    const Eigen::Index n = P.rows();
    std::vector<int> local(static_cast<size_t>(n), -1);
    for (size_t k = 0; k < p.feature.size(); ++k) local[static_cast<size_t>(p.feature[k])] = static_cast<int>(k);
    const auto nf = static_cast<Eigen::Index>(p.feature.size());
    blend::MethodOutput out;
    out.positions = p.fitted;  // smooth rows: 𝒫′
    if (nf == 0) return out;
    const Eigen::MatrixXd delta = L * Eigen::MatrixXd(P);  // n×3
    // K_ff and the right-hand side L_fs x_s − s δ_f.
    std::vector<Eigen::Triplet<double>> trip;
    Eigen::MatrixXd rhs(nf, 3);
    for (Eigen::Index k = 0; k < nf; ++k) rhs.row(k) = -scale * delta.row(p.feature[static_cast<size_t>(k)]);
    for (int col = 0; col < L.outerSize(); ++col)
      for (Eigen::SparseMatrix<double>::InnerIterator it(L, col); it; ++it) {
        const int row = static_cast<int>(it.row());
        const int lr = local[static_cast<size_t>(row)], lc = local[static_cast<size_t>(col)];
        if (lr < 0) continue;
        if (lc >= 0)
          trip.emplace_back(lr, lc, -it.value());
        else
          rhs.row(lr) += it.value() * p.fitted.row(col);
      }
    Eigen::SparseMatrix<double> K(nf, nf);
    K.setFromTriplets(trip.begin(), trip.end());
    auto solver = blend::solvers::make_linear_solver(o.solver);
    solver->compute(K);
    const double precompute_seconds = t0.seconds();
    const blend::Timer t1;
    const Eigen::MatrixXd X = solver->solve(rhs);
    for (Eigen::Index k = 0; k < nf; ++k) out.positions.row(p.feature[static_cast<size_t>(k)]) = X.row(k);
    out.relative_residual = solver->last_report().relative_residual;
    out.seconds_precompute = precompute_seconds;
    out.seconds_solve = t1.seconds();
    out.metrics["detail_scale"] = scale;
    out.metrics["free_vertices"] = static_cast<double>(nf);
    return out;
  }
};

}  // namespace

namespace blend::examples {

void register_laplacian_coords_method() {
  register_reconstruction_method(
      "laplacian-coords", [] { return std::make_unique<LaplacianCoordsMethod>(); },
      "plain Laplacian coordinates (example plugin, examples/laplacian_coords_method.cpp)");
}

}  // namespace blend::examples
