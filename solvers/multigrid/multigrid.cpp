// MultigridSolver: options, construction of the hierarchy in factor()
// (renumbering, directly factored components, Galerkin levels, coarsest
// factor) and its accessors. The cycle is in cycle.cpp, the outer
// iterations in solve.cpp, the coarsening in aggregation.cpp.
#include "solvers/common/timer.h"
#include "solvers/multigrid/multigrid.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "solvers/linear/cholmod_solver.h"
#include "solvers/multigrid/detail_setup.h"
#include "solvers/multigrid/detail_solver.h"

namespace blend::solvers {

using mg_detail::Index;
using mg_detail::RowSpMat;

MultigridSolver::MultigridSolver(const LinearSolverOptions& options, const MultigridOptions& mg)
    : SpdSolverBase(options), mg_(mg) {
  if (mg.smoothing_steps < 1) throw SolverError("MultigridOptions: smoothing_steps must be >= 1");
  if (!std::isfinite(mg.chebyshev_ratio) || mg.chebyshev_ratio <= 1.0) {
    throw SolverError("MultigridOptions: chebyshev_ratio must be finite and > 1");
  }
  if (mg.threads < 1) throw SolverError("MultigridOptions: threads must be >= 1");
  if (mg.parallel_min_rows < 0)
    throw SolverError("MultigridOptions: parallel_min_rows must be >= 0");
  if (mg.direct_component_size < 0) {
    throw SolverError("MultigridOptions: direct_component_size must be >= 0");
  }
  if (mg.default_max_iterations < 1) {
    throw SolverError("MultigridOptions: default_max_iterations must be >= 1");
  }
  mg_detail::check_aggregation(mg.aggregation);
  impl_ = std::make_unique<Impl>();
}

MultigridSolver::MultigridSolver(const LinearSolverOptions& options, const MultigridOptions& mg,
                                 MultigridHierarchy hierarchy)
    : MultigridSolver(options, mg) {
  hierarchy.validate();
  geometric_ = std::move(hierarchy);
}

MultigridSolver::~MultigridSolver() = default;

void MultigridSolver::set_near_null_space(Eigen::MatrixXd near_null) {
  mg_detail::check_near_null(near_null);
  near_null_ = std::move(near_null);
}

MultigridOptions fourth_order_multigrid_options(bool pcg) {
  MultigridOptions o;
  o.pcg = pcg;
  o.cycle = MultigridCycle::K;
  o.aggregation.strength = 0.05;
  return o;
}

bool uses_near_null_space(const LinearSolver& solver) {
  const auto* mg = dynamic_cast<const MultigridSolver*>(&solver);
  return mg && !mg->geometric();
}

bool set_near_null_space(LinearSolver& solver, const Eigen::MatrixXd& near_null) {
  if (!uses_near_null_space(solver)) return false;
  static_cast<MultigridSolver&>(solver).set_near_null_space(near_null);
  return true;
}

Eigen::Index MultigridSolver::direct_unknowns() const { return impl_->n_direct; }

const LinearSolver* MultigridSolver::direct_solver() const { return impl_->direct.get(); }

std::vector<Eigen::Index> MultigridSolver::level_sizes() const {
  std::vector<Eigen::Index> s;
  for (const auto& L : impl_->levels) s.push_back(L.A.rows());
  return s;
}

double MultigridSolver::operator_complexity() const {
  if (impl_->levels.empty()) return 0.0;
  double total = 0.0;
  for (const auto& L : impl_->levels) total += static_cast<double>(L.A.nonZeros());
  return total / static_cast<double>(impl_->levels.front().A.nonZeros());
}

std::size_t MultigridSolver::memory_bytes() const {
  std::size_t b = 0;
  auto sp = [](const auto& M) {
    return static_cast<std::size_t>(M.nonZeros()) * (sizeof(double) + sizeof(int)) +
           static_cast<std::size_t>(M.outerSize() + 1) * sizeof(int);
  };
  for (const auto& L : impl_->levels) {
    b += sp(L.A) + sp(L.P) + sp(L.Pr) + sp(L.T) + sp(L.Tr);
    b += static_cast<std::size_t>(L.x.size() + L.b.size() + L.r.size() + L.d.size() +
                                  L.xn.size() + L.inv_diag.size() + L.kb.size() +
                                  L.kc.size() + L.kv.size() + L.kw.size()) *
         sizeof(double);
  }
  b += static_cast<std::size_t>(impl_->order.size()) * sizeof(int);
  b += static_cast<std::size_t>(impl_->coarse_nnz) * (sizeof(double) + sizeof(int));
  b += sp(impl_->direct_A);
  return b;
}

void MultigridSolver::analyze_lower(const SpMat& lower) {
  impl_->levels.clear();
  if (geometric_ && geometric_->fine_size() != lower.rows() && geometric_->levels() > 1) {
    fail("hierarchy fine size " + std::to_string(geometric_->fine_size()) +
         " differs from the system size " + std::to_string(lower.rows()) +
         " (for a system restricted to free unknowns use restrict_hierarchy)");
  }
}

SpMat MultigridSolver::full_matrix(const SpMat& lower) {
  Impl& im = *impl_;
  im.levels.clear();
  if (geometric_ && geometric_->levels() > 1 && geometric_->fine_size() != lower.rows()) {
    fail("hierarchy fine size " + std::to_string(geometric_->fine_size()) +
         " differs from the system size " + std::to_string(lower.rows()) +
         " (for a system restricted to free unknowns use restrict_hierarchy)");
  }
  // Renumber the unknowns breadth-first: the kernels' accesses to x then
  // stay local in memory (Loop-subdivided and decimated meshes number their
  // vertices far from their neighbours).
  im.order.resize(0);
  im.n_direct = 0;
  SpMat().swap(im.direct_A);
  const Index n = lower.rows();
  const bool split = mg_.direct_component_size > 0 && !geometric_ && n > 0;
  std::vector<int> new_of_old;
  if (split || (mg_.reorder && !geometric_ && n > 1)) {
    std::vector<int> sizes;
    new_of_old = mg_detail::breadth_first_order(lower, split ? &sizes : nullptr);
    if (split)
      im.n_direct =
          mg_detail::move_small_components_last(new_of_old, sizes, mg_.direct_component_size);
    im.order.resize(n);
    for (Index i = 0; i < n; ++i) im.order.indices()[i] = new_of_old[static_cast<std::size_t>(i)];
  }
  const int threads = n >= mg_.parallel_min_rows ? mg_.threads : 1;
  if (im.n_direct == 0) {
    im.direct.reset();
    return mg_detail::full_from_lower(lower, new_of_old, threads);
  }
  // The small components: the trailing unknowns, a diagonal block of their
  // own (no entry couples components), factored by CHOLMOD.
  const Index n_mg = n - im.n_direct;
  {
    SpMat Ad = mg_detail::full_from_lower(lower, new_of_old, threads, n_mg, im.n_direct);
    if (!im.direct) im.direct = std::make_unique<CholmodSolver>(options());
    try {
      im.direct->factor(Ad);  // analyses only when the pattern changed
    } catch (const SolverError& e) {
      im.n_direct = 0;
      fail(std::string("directly factored components (") + std::to_string(Ad.rows()) +
           " unknowns): " + e.what());
    }
    SpMat lower_d = Ad.triangularView<Eigen::Lower>();  // what the residuals need
    im.direct_A.swap(lower_d);
  }
  return mg_detail::full_from_lower(lower, new_of_old, threads, 0, n_mg);
}

void MultigridSolver::factor_lower(const SpMat& lower) {
  const Timer t0;
  SpMat A = full_matrix(lower);
  factor_full(A);
  setup_seconds_ = t0.seconds();
}

void MultigridSolver::factor_lower_owned(SpMat&& lower) {
  const Timer t0;
  SpMat A = full_matrix(lower);
  SpMat().swap(lower);  // the hierarchy's finest level is the only copy from here on
  factor_full(A);
  setup_seconds_ = t0.seconds();
}

void MultigridSolver::factor_full(SpMat& A) {
  Impl& im = *impl_;
  im.levels.clear();
  im.chebyshev_ratio = mg_.chebyshev_ratio;
  im.smoothing_steps = mg_.smoothing_steps;
  im.cycle_kind = mg_.cycle;
  const AggregationOptions& ag = mg_.aggregation;
  const bool block = !geometric_ && near_null_.size() > 0;
  const Index n_all = A.rows() + im.n_direct;
  if (block && near_null_.rows() != n_all) {
    fail("near-null space has " + std::to_string(near_null_.rows()) + " rows for " +
         std::to_string(n_all) + " unknowns");
  }
  if (A.rows() == 0) {  // every component factored directly (or a 0 × 0 system)
    im.coarse_nnz = 0;
    return;
  }
  Eigen::MatrixXd null;
  std::vector<int> node_of;
  int n_nodes = static_cast<int>(A.rows());
  if (block) {
    null = im.order.size() > 0 ? Eigen::MatrixXd((im.order * near_null_).topRows(A.rows()))
                               : near_null_;
    node_of.resize(static_cast<std::size_t>(A.rows()));
    for (Index i = 0; i < A.rows(); ++i) node_of[static_cast<std::size_t>(i)] = static_cast<int>(i);
  }
  // Room for every level, so the in-place levels below never move.
  im.levels.reserve(static_cast<std::size_t>(
      std::max(ag.max_levels, geometric_ ? geometric_->levels() : 1)));
  for (std::size_t l = 0;; ++l) {
    Impl::Level& L = im.levels.emplace_back();  // built in place: never moved or copied
    L.A.swap(A);
    const Index n = L.A.rows();
    const Eigen::VectorXd d = mg_detail::diagonal(L.A);
    if (!(d.minCoeff() > 0.0)) {
      im.levels.clear();
      fail("level " + std::to_string(l) +
           " has a non-positive diagonal entry (a coarse unknown without fine support?)");
    }
    L.inv_diag = d.cwiseInverse();
    L.lmax = mg_detail::lambda_max_jacobi(L.A, L.inv_diag);
    L.threads = n >= mg_.parallel_min_rows ? mg_.threads : 1;
    bool coarsest = true;
    if (geometric_) {
      if (l < geometric_->prolongations.size()) {
        L.P = geometric_->prolongations[l];
        coarsest = false;
      }
    } else if (n > ag.coarse_size && static_cast<int>(l) + 1 < ag.max_levels) {
      mg_detail::Coarsening c =
          mg_detail::coarsen(L.A, L.inv_diag, L.lmax, ag, block, node_of, n_nodes, null, L.threads);
      if (c.columns() > 0 && c.columns() < n) {
        coarsest = false;
        if (block) {
          // Near-null aggregation keeps only the tentative T: the cycle
          // applies P = T − ω D⁻¹ A T through A (stored anyway), so the
          // level holds no smoothed prolongation; its rows serve only the
          // Galerkin product below.
          L.implicit = true;
          L.omega = c.omega;
          L.T.swap(c.T);  // swaps: Eigen 3.4's sparse matrices copy on std::move
          L.Tr.swap(c.Tr);
          SpMat Ac = c.Pr.rows() > 0 ? mg_detail::galerkin_smoothed(L.A, L.inv_diag, L.omega, L.T,
                                                                    c.Pr, L.threads)
                                     : mg_detail::galerkin(L.A, L.T, L.Tr, L.threads);
          RowSpMat().swap(c.Pr);
          A.swap(Ac);
        } else {
          L.P.swap(c.P);
        }
      }
    }
    if (!coarsest && !L.implicit) {
      L.P.makeCompressed();
      L.Pr = L.P;
      SpMat Ac = mg_detail::galerkin(L.A, L.P, L.Pr, L.threads);
      A.swap(Ac);
    }
    if (coarsest) break;
  }
  Impl::Level& C = im.levels.back();
  im.coarse.compute(C.A);
  if (im.coarse.info() != Eigen::Success) {
    im.levels.clear();
    fail("matrix is not positive definite (Cholesky of the coarsest level, " +
         std::to_string(C.A.rows()) + " unknowns, failed)");
  }
  im.coarse_nnz = im.coarse.matrixL().nestedExpression().nonZeros();
}

}  // namespace blend::solvers
