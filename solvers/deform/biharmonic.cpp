#include "solvers/deform/biharmonic.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "solvers/common/timer.h"
#include "solvers/linear/quadratic.h"

namespace blend::solvers {

namespace {



[[noreturn]] void fail(const std::string& what) { throw SolverError("biharmonic: " + what); }

}  // namespace

struct BiharmonicDeformer::Impl {
  BiharmonicOptions options;
  Eigen::Index n = 0;
  RowMatX3 V0;
  SpMat K;                 ///< −L (full storage)
  Eigen::VectorXd inv_mass;
  std::vector<int> constrained;
  std::vector<char> is_constrained;
  FixedQuadratic quadratic;
  double precompute_seconds = 0.0;

  /// Split-form Q·D = K (M⁻¹ (K D)) (sign of K irrelevant: K M⁻¹ K = L M⁻¹ L).
  Eigen::MatrixXd apply_q(const Eigen::MatrixXd& D) const {
    Eigen::MatrixXd W = K * D;
    W = inv_mass.asDiagonal() * W;
    return K * W;
  }
};

BiharmonicDeformer::BiharmonicDeformer() = default;
BiharmonicDeformer::~BiharmonicDeformer() = default;
BiharmonicDeformer::BiharmonicDeformer(BiharmonicDeformer&&) noexcept = default;
BiharmonicDeformer& BiharmonicDeformer::operator=(BiharmonicDeformer&&) noexcept = default;

void BiharmonicDeformer::precompute(const Eigen::Ref<const RowMatX3>& V0,
                                    const Eigen::Ref<const RowMatX3i>& F,
                                    const std::vector<int>& constrained,
                                    const BiharmonicOptions& options) {
  const Timer t0;
  impl_.reset();
  if (!(options.refinement_threshold >= 0) || !std::isfinite(options.refinement_threshold)) {
    fail("options.refinement_threshold must be finite and >= 0");
  }
  if (options.max_refinement_steps < 0) fail("options.max_refinement_steps must be >= 0");
  const Eigen::Index n = V0.rows();
  if (n == 0) fail("V0 has no vertices");
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->n = n;
  impl->V0 = V0;
  Eigen::VectorXd mass;
  int num_components = 0;
  Eigen::VectorXi component;
  try {
    impl->K = -cotan_laplacian(V0, F, options.cotan);  // validates V0, F
    mass = mass_diagonal(V0, F, options.mass);
    component = vertex_components(n, F, num_components);
  } catch (const SolverError& e) {
    fail(e.what());
  }
  impl->K.makeCompressed();

  if (constrained.empty()) fail("the constrained set is empty");
  impl->is_constrained.assign(static_cast<std::size_t>(n), 0);
  std::vector<char> has(static_cast<std::size_t>(num_components), 0);
  for (std::size_t q = 0; q < constrained.size(); ++q) {
    const int i = constrained[q];
    if (i < 0 || i >= n) {
      fail("constrained index " + std::to_string(i) + " (entry " + std::to_string(q) +
           ") is outside [0, " + std::to_string(n) + ")");
    }
    if (impl->is_constrained[i]) fail("constrained index " + std::to_string(i) + " is listed twice");
    impl->is_constrained[i] = 1;
    has[component[i]] = 1;
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (has[component[i]]) continue;
    if (impl->K.outerIndexPtr()[i + 1] == impl->K.outerIndexPtr()[i]) {
      fail("vertex " + std::to_string(i) +
           " is in no triangle and not constrained: its displacement is undetermined");
    }
    fail("the connected component containing vertex " + std::to_string(i) +
         " has no constrained vertex: its displacement is undetermined");
  }

  impl->inv_mass.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) impl->inv_mass[i] = mass[i] > 0 ? 1.0 / mass[i] : 0.0;
  const SpMat MinvK = impl->inv_mass.asDiagonal() * impl->K;
  const SpMat Q = (impl->K * MinvK).pruned();
  try {
    impl->quadratic.precompute(Q, constrained, options.backend, options.linear_solver);
  } catch (const SolverError& e) {
    fail(e.what());
  }
  impl->constrained = constrained;
  impl->precompute_seconds = t0.seconds();
  impl_ = std::move(impl);
}

BiharmonicResult BiharmonicDeformer::solve(const Eigen::Ref<const RowMatX3>& displacements) {
  if (!impl_) fail("solve() called before a successful precompute()");
  Impl& d = *impl_;
  const Timer t0;
  const auto nk = static_cast<Eigen::Index>(d.constrained.size());
  if (displacements.rows() != nk) {
    fail("displacements has " + std::to_string(displacements.rows()) +
         " rows, expected one per constrained vertex (" + std::to_string(nk) + ")");
  }
  for (Eigen::Index k = 0; k < nk; ++k) {
    if (!displacements.row(k).allFinite()) {
      fail("displacement/target " + std::to_string(k) + " (vertex " +
           std::to_string(d.constrained[k]) + ") is not finite");
    }
  }
  const Eigen::MatrixXd Y = displacements;
  Eigen::MatrixXd D;
  try {
    D = d.quadratic.solve(Y);
  } catch (const SolverError& e) {
    fail(e.what());
  }

  // Split-form residual on the free rows, relative to the right-hand side
  // −(Q_fk d_k)_f = −(Q D_k)_f with D_k the constrained part alone.
  auto free_part = [&](Eigen::MatrixXd X) {
    for (Eigen::Index i = 0; i < d.n; ++i)
      if (d.is_constrained[i]) X.row(i).setZero();
    return X;
  };
  Eigen::MatrixXd Dk = Eigen::MatrixXd::Zero(d.n, 3);
  for (Eigen::Index k = 0; k < nk; ++k) Dk.row(d.constrained[k]) = Y.row(k);
  const Eigen::VectorXd rhs_norm = free_part(d.apply_q(Dk)).colwise().norm();
  auto residual = [&](const Eigen::MatrixXd& r) {
    double worst = 0.0;
    for (int c = 0; c < 3; ++c) {
      const double rn = r.col(c).norm();
      worst = std::max(worst, rhs_norm[c] > 0 ? rn / rhs_norm[c] : rn);
    }
    return worst;
  };
  Eigen::MatrixXd r = free_part(d.apply_q(D));
  double res = residual(r);
  int steps = 0;
  const Eigen::MatrixXd zero_known = Eigen::MatrixXd::Zero(nk, 3);
  while (res > d.options.refinement_threshold && steps < d.options.max_refinement_steps) {
    // δ_f = −Q_ff⁻¹ r_f (FixedQuadratic: x_f = Q_ff⁻¹(−b_f − Q_fk·0)).
    const Eigen::MatrixXd delta = d.quadratic.solve(zero_known, r);
    const Eigen::MatrixXd trial = D + delta;
    const Eigen::MatrixXd r_trial = free_part(d.apply_q(trial));
    const double res_trial = residual(r_trial);
    ++steps;
    if (!(res_trial < res)) break;  // stagnation: keep the better one
    D = trial;
    r = r_trial;
    res = res_trial;
  }

  BiharmonicResult result;
  result.displacements = D;
  for (Eigen::Index k = 0; k < nk; ++k) result.displacements.row(d.constrained[k]) = Y.row(k);
  result.positions = d.V0 + result.displacements;
  result.relative_residual = res;
  result.refinement_steps = steps;
  result.precompute_seconds = d.precompute_seconds;
  result.solve_seconds = t0.seconds();
  return result;
}

BiharmonicResult BiharmonicDeformer::solve_targets(const Eigen::Ref<const RowMatX3>& targets) {
  if (!impl_) fail("solve_targets() called before a successful precompute()");
  const auto nk = static_cast<Eigen::Index>(impl_->constrained.size());
  if (targets.rows() != nk) {
    fail("targets has " + std::to_string(targets.rows()) +
         " rows, expected one per constrained vertex (" + std::to_string(nk) + ")");
  }
  RowMatX3 disp(nk, 3);
  for (Eigen::Index k = 0; k < nk; ++k)
    disp.row(k) = targets.row(k) - impl_->V0.row(impl_->constrained[k]);
  return solve(disp);
}

bool BiharmonicDeformer::ready() const { return impl_ != nullptr; }

const std::vector<int>& BiharmonicDeformer::constrained() const {
  static const std::vector<int> none;
  return impl_ ? impl_->constrained : none;
}

Eigen::Index BiharmonicDeformer::num_vertices() const { return impl_ ? impl_->n : 0; }

double BiharmonicDeformer::precompute_seconds() const {
  return impl_ ? impl_->precompute_seconds : 0.0;
}

BiharmonicResult biharmonic_deform(const Eigen::Ref<const RowMatX3>& V0,
                                   const Eigen::Ref<const RowMatX3i>& F,
                                   const std::vector<int>& constrained,
                                   const Eigen::Ref<const RowMatX3>& targets,
                                   const BiharmonicOptions& options) {
  BiharmonicDeformer deformer;
  deformer.precompute(V0, F, constrained, options);
  return deformer.solve_targets(targets);
}

}  // namespace blend::solvers
