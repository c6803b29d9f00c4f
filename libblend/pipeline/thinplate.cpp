#include "libblend/pipeline/thinplate.h"

#include <cmath>
#include <algorithm>
#include <sstream>
#include <vector>

#include "libblend/core/errors.h"
#include "libblend/core/topology.h"
#include "libblend/core/validate.h"
#include "libblend/pipeline/segment.h"
#include "solvers/common/parallel.h"
#include "solvers/common/timer.h"
#include "solvers/multigrid/multigrid.h"

namespace blend {

namespace {

/// Columns `cols` of the CSC matrix L, in that order.
SparseMatrix select_columns(const SparseMatrix& L, const std::vector<int>& cols) {
  SparseMatrix out(L.rows(), static_cast<Eigen::Index>(cols.size()));
  Eigen::VectorXi nnz(static_cast<Eigen::Index>(cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k)
    nnz[static_cast<Eigen::Index>(k)] =
        static_cast<int>(L.outerIndexPtr()[cols[k] + 1] - L.outerIndexPtr()[cols[k]]);
  out.reserve(nnz);
  for (std::size_t k = 0; k < cols.size(); ++k)
    for (SparseMatrix::InnerIterator it(L, cols[k]); it; ++it)
      out.insert(it.row(), static_cast<Eigen::Index>(k)) = it.value();
  out.makeCompressed();
  return out;
}

/// The lower triangle of Q_ff = (L M⁻¹ L)[f, f] for the free vertices f (L
/// symmetric, full storage; slot maps a vertex to its position in f, −1
/// when fixed). Column j holds Σ_k L_k,f_j / m_k · L_i,k over the rows k of
/// L's column f_j, for the free i at or below f_j: only the entries the
/// solvers read, each column on its own (parallel), summed in a fixed order.
SparseMatrix biharmonic_free_lower(const SparseMatrix& L, const Eigen::VectorXd& inv_mass,
                                   const std::vector<int>& free_idx,
                                   const std::vector<int>& slot, int threads) {
  const auto nf = static_cast<Eigen::Index>(free_idx.size());
  struct Columns {
    std::vector<int> count, rows;
    std::vector<double> values;
  };
  constexpr std::ptrdiff_t kGrain = 4096;
  const std::ptrdiff_t ranges = std::max<std::ptrdiff_t>(
      1, std::min<std::ptrdiff_t>(solvers::resolve_threads(threads), nf / kGrain));
  std::vector<Columns> parts(static_cast<std::size_t>(ranges));
  solvers::parallel_blocks(static_cast<int>(ranges), parts.size(), [&](std::size_t r) {
    const Eigen::Index j0 = nf * static_cast<Eigen::Index>(r) / ranges;
    const Eigen::Index j1 = nf * static_cast<Eigen::Index>(r + 1) / ranges;
    Columns& out = parts[r];
    std::vector<double> acc(static_cast<std::size_t>(nf), 0.0);
    std::vector<Eigen::Index> mark(static_cast<std::size_t>(nf), -1);  // column last touched
    std::vector<int> touched;
    for (Eigen::Index j = j0; j < j1; ++j) {
      const int fj = free_idx[static_cast<std::size_t>(j)];
      for (SparseMatrix::InnerIterator kt(L, fj); kt; ++kt) {
        const double w = kt.value() * inv_mass[kt.row()];
        for (SparseMatrix::InnerIterator it(L, kt.row()); it; ++it) {
          const int i = slot[static_cast<std::size_t>(it.row())];
          if (i < j) continue;  // fixed (−1) or above the diagonal
          if (mark[static_cast<std::size_t>(i)] != j) {
            mark[static_cast<std::size_t>(i)] = j;
            touched.push_back(i);
          }
          acc[static_cast<std::size_t>(i)] += w * it.value();
        }
      }
      std::sort(touched.begin(), touched.end());
      out.count.push_back(static_cast<int>(touched.size()));
      for (int i : touched) {
        out.rows.push_back(i);
        out.values.push_back(acc[static_cast<std::size_t>(i)]);
        acc[static_cast<std::size_t>(i)] = 0.0;
      }
      touched.clear();
    }
  });
  Eigen::Index nnz = 0;
  for (const auto& p : parts) nnz += static_cast<Eigen::Index>(p.rows.size());
  SparseMatrix Q(nf, nf);
  Q.resizeNonZeros(nnz);
  Eigen::Index k = 0, j = 0;
  for (const auto& p : parts) {
    std::size_t e = 0;
    for (int c : p.count) {
      Q.outerIndexPtr()[j++] = static_cast<int>(k);
      for (int t = 0; t < c; ++t, ++e, ++k) {
        Q.innerIndexPtr()[k] = p.rows[e];
        Q.valuePtr()[k] = p.values[e];
      }
    }
  }
  Q.outerIndexPtr()[nf] = static_cast<int>(k);
  return Q;
}

/// Rows `rows` of a dense n×c block.
Eigen::MatrixXd gather(const Eigen::Ref<const MatX3>& V, const std::vector<int>& rows) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), 3);
  for (std::size_t k = 0; k < rows.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = V.row(rows[k]);
  return out;
}

/// Sub-block L[rows, cols] (slot maps a vertex to its position in `cols`,
/// −1 when absent).
SparseMatrix block(const SparseMatrix& L, const std::vector<int>& rows,
                   const std::vector<int>& cols_slot, Eigen::Index ncols) {
  std::vector<Eigen::Triplet<double>> t;
  std::vector<int> row_slot(static_cast<std::size_t>(L.rows()), -1);
  for (std::size_t k = 0; k < rows.size(); ++k) row_slot[static_cast<std::size_t>(rows[k])] = static_cast<int>(k);
  for (Eigen::Index c = 0; c < L.outerSize(); ++c) {
    const int sc = cols_slot[static_cast<std::size_t>(c)];
    if (sc < 0) continue;
    for (SparseMatrix::InnerIterator it(L, c); it; ++it) {
      const int sr = row_slot[static_cast<std::size_t>(it.row())];
      if (sr >= 0) t.emplace_back(sr, sc, it.value());
    }
  }
  SparseMatrix out(static_cast<Eigen::Index>(rows.size()), ncols);
  out.setFromTriplets(t.begin(), t.end());
  return out;
}

/// The backend named by options.solver. The built-in multigrid names get
/// the fourth-order options for the bi-Laplacian, and factor the free set's
/// components of at most options.multigrid_direct_size vertices directly.
std::unique_ptr<solvers::LinearSolver> make_backend(const ThinPlateOptions& options,
                                                    const solvers::LinearSolverOptions& lso,
                                                    bool fourth_order) {
  if (options.solver != "mg-pcg" && options.solver != "multigrid")
    return solvers::make_linear_solver(options.solver, lso);
  const bool pcg = options.solver == "mg-pcg";
  solvers::MultigridOptions mo;
  if (fourth_order) mo = solvers::fourth_order_multigrid_options(pcg);
  mo.pcg = pcg;
  mo.direct_component_size = options.multigrid_direct_size;
  return std::make_unique<solvers::MultigridSolver>(lso, mo);
}

void merge_report(ThinPlateDiagnostics& d, const solvers::SolveReport& r) {
  d.relative_residual = std::max(d.relative_residual, r.relative_residual);
  d.refinement_steps += r.refinement_steps;
  d.iterations = std::max(d.iterations, r.iterations);
  d.converged = d.converged && r.converged;
}

}  // namespace

void ThinPlateSolver::precompute(const Mesh& patch, const std::vector<int>& feature,
                                 const ThinPlateOptions& options) {
  precompute_with(patch, feature, options, nullptr);
}

void ThinPlateSolver::precompute(const Mesh& patch, const std::vector<int>& feature,
                                 const ThinPlateOptions& options, const SparseMatrix& laplacian) {
  const auto n = static_cast<Eigen::Index>(patch.n_vertices());
  if (laplacian.rows() != n || laplacian.cols() != n)
    throw InvalidInput("thin_plate: the given Laplacian is " + std::to_string(laplacian.rows()) +
                       "×" + std::to_string(laplacian.cols()) + ", expected " +
                       std::to_string(n) + "×" + std::to_string(n) + " (one row per vertex)");
  precompute_with(patch, feature, options, &laplacian);
}

void ThinPlateSolver::precompute_with(const Mesh& patch, const std::vector<int>& feature,
                                      const ThinPlateOptions& options,
                                      const SparseMatrix* laplacian) {
  ready_ = false;
  solver_.reset();
  y_solver_.reset();
  const Timer t_start;
  if (!(std::isfinite(options.refinement_threshold) && options.refinement_threshold >= 0.0))
    throw InvalidInput("thin_plate: invalid option refinement_threshold (must be finite, >= 0)");
  if (options.max_refinement_steps < 0)
    throw InvalidInput("thin_plate: invalid option max_refinement_steps (must be >= 0)");
  if (options.num_threads < 0)
    throw InvalidInput("thin_plate: invalid option num_threads (must be >= 0)");
  if (!(options.max_residual > 0.0))
    throw InvalidInput("thin_plate: invalid option max_residual (must be > 0)");
  if (!(std::isfinite(options.tolerance) && options.tolerance > 0.0))
    throw InvalidInput("thin_plate: invalid option tolerance (must be finite, > 0)");
  if (options.multigrid_direct_size < 0)
    throw InvalidInput("thin_plate: invalid option multigrid_direct_size (must be >= 0)");
  const int n = static_cast<int>(patch.n_vertices());
  if (n == 0 || patch.n_faces() == 0) throw InvalidInput("thin_plate: the patch is empty");
  require_valid(validate(patch), "thin_plate: patch", /*allow_isolated=*/false);

  // Free / fixed split.
  std::vector<std::uint8_t> is_free(static_cast<std::size_t>(n), 0);
  for (std::size_t k = 0; k < feature.size(); ++k) {
    const int v = feature[k];
    if (v < 0 || v >= n)
      throw InvalidInput("thin_plate: feature index " + std::to_string(v) + " (entry " +
                         std::to_string(k) + ") is out of range [0, " + std::to_string(n) + ")");
    if (is_free[static_cast<std::size_t>(v)])
      throw InvalidInput("thin_plate: feature index " + std::to_string(v) + " is listed twice");
    is_free[static_cast<std::size_t>(v)] = 1;
  }
  std::vector<int> free_idx, fixed_idx;
  for (int i = 0; i < n; ++i) (is_free[static_cast<std::size_t>(i)] ? free_idx : fixed_idx).push_back(i);
  if (fixed_idx.empty())
    throw InvalidInput("thin_plate: every vertex is a feature vertex; the thin-plate needs fixed "
                       "(smooth) vertices to interpolate");
  // Each component needs a fixed vertex, else Q_ff is singular (constants).
  const Components cc = connected_components(patch);
  std::vector<int> fixed_count(static_cast<std::size_t>(cc.count), 0);
  for (int v : fixed_idx) ++fixed_count[static_cast<std::size_t>(cc.label[static_cast<std::size_t>(v)])];
  for (int c = 0; c < cc.count; ++c) {
    if (fixed_count[static_cast<std::size_t>(c)] > 0) continue;
    const auto members = cc.members()[static_cast<std::size_t>(c)];
    throw TopologyError("thin_plate: connected component " + std::to_string(c) + " (" +
                        std::to_string(members.size()) + " vertices, first vertex " +
                        std::to_string(members.front()) +
                        ") has no smooth (fixed) vertex, so its thin-plate is undetermined");
  }

  ThinPlateDiagnostics d;
  d.free_vertices = static_cast<int>(free_idx.size());
  d.fixed_vertices = static_cast<int>(fixed_idx.size());
  solvers::LinearSolverOptions lso;
  lso.tolerance = options.tolerance;
  lso.refinement_threshold = options.refinement_threshold;
  lso.max_refinement_steps = options.max_refinement_steps;
  lso.num_threads = options.num_threads;

  Timer t0;
  SparseMatrix L = laplacian != nullptr ? *laplacian : cotan_laplacian(patch);
  Eigen::VectorXd mass = mass_diagonal(patch, options.mass);
  const Eigen::VectorXd inv_mass = mass.cwiseInverse();
  std::unique_ptr<solvers::LinearSolver> solver, y_solver;
  SparseMatrix A, Lyk, Lfs;
  std::vector<int> y_unknown, y_known;
  if (free_idx.empty()) {
    d.seconds_build = t0.seconds();
  } else if (options.method == ThinPlateMethod::Biharmonic) {
    A = select_columns(L, free_idx);
    std::vector<int> slot(static_cast<std::size_t>(n), -1);
    for (std::size_t k = 0; k < free_idx.size(); ++k)
      slot[static_cast<std::size_t>(free_idx[k])] = static_cast<int>(k);
    const SparseMatrix Qff = biharmonic_free_lower(L, inv_mass, free_idx, slot, options.num_threads);
    // Stored nonzeros of the symmetric matrix (both triangles).
    d.system_nonzeros = 2 * Qff.nonZeros() - Qff.rows();
    d.seconds_build = t0.seconds();
    t0.restart();
    // An algebraic multigrid needs the bi-Laplacian's near-null space (locally
    // linear functions) to coarsen a fourth-order system, and the built-in
    // names get the fourth-order options; other backends ignore the space.
    solver = make_backend(options, lso, /*fourth_order=*/true);
    if (solvers::uses_near_null_space(*solver)) {
      const Eigen::MatrixXd P = points(patch)(free_idx, Eigen::all);
      solvers::set_near_null_space(*solver, solvers::polynomial_near_null(P, 1));
    }
    solver->compute(Qff);
    d.seconds_factor = t0.seconds();
  } else {
    // y unknowns: free vertices and smooth vertices with a free neighbour.
    std::vector<std::uint8_t> in_y = is_free;
    for (int v : free_idx)
      for (auto vv : patch.vv_range(VH(v))) in_y[static_cast<std::size_t>(vv.idx())] = 1;
    for (int i = 0; i < n; ++i) (in_y[static_cast<std::size_t>(i)] ? y_unknown : y_known).push_back(i);
    if (y_known.empty())
      throw InvalidInput("thin_plate: the split method needs smooth vertices at least two rings "
                         "away from every feature (none here); use the biharmonic method");
    std::vector<int> slot_u(static_cast<std::size_t>(n), -1), slot_k(static_cast<std::size_t>(n), -1),
        slot_f(static_cast<std::size_t>(n), -1), slot_s(static_cast<std::size_t>(n), -1);
    for (std::size_t k = 0; k < y_unknown.size(); ++k) slot_u[static_cast<std::size_t>(y_unknown[k])] = static_cast<int>(k);
    for (std::size_t k = 0; k < y_known.size(); ++k) slot_k[static_cast<std::size_t>(y_known[k])] = static_cast<int>(k);
    for (std::size_t k = 0; k < free_idx.size(); ++k) slot_f[static_cast<std::size_t>(free_idx[k])] = static_cast<int>(k);
    for (std::size_t k = 0; k < fixed_idx.size(); ++k) slot_s[static_cast<std::size_t>(fixed_idx[k])] = static_cast<int>(k);
    const SparseMatrix Luu = -block(L, y_unknown, slot_u, static_cast<Eigen::Index>(y_unknown.size()));
    Lyk = block(L, y_unknown, slot_k, static_cast<Eigen::Index>(y_known.size()));
    const SparseMatrix Lff = -block(L, free_idx, slot_f, static_cast<Eigen::Index>(free_idx.size()));
    Lfs = block(L, free_idx, slot_s, static_cast<Eigen::Index>(fixed_idx.size()));
    d.system_nonzeros = Luu.nonZeros() + Lff.nonZeros();
    d.seconds_build = t0.seconds();
    t0.restart();
    y_solver = make_backend(options, lso, /*fourth_order=*/false);
    y_solver->compute(Luu);
    solver = make_backend(options, lso, /*fourth_order=*/false);
    solver->compute(Lff);
    d.seconds_factor = t0.seconds();
  }
  d.seconds_total = t_start.seconds();

  options_ = options;
  n_ = n;
  free_ = std::move(free_idx);
  fixed_ = std::move(fixed_idx);
  L_ = std::move(L);
  A_ = std::move(A);
  mass_ = std::move(mass);
  inv_mass_ = inv_mass;
  solver_ = std::move(solver);
  y_solver_ = std::move(y_solver);
  y_unknown_ = std::move(y_unknown);
  y_known_ = std::move(y_known);
  Lyk_ = std::move(Lyk);
  Lfs_ = std::move(Lfs);
  diag_ = d;
  ready_ = true;
}

MatX3 ThinPlateSolver::solve(const Eigen::Ref<const MatX3>& V) {
  if (!ready_) throw SolverError("ThinPlateSolver: solve() called before a successful precompute()");
  if (V.rows() != n_)
    throw InvalidInput("thin_plate: positions have " + std::to_string(V.rows()) +
                       " rows, expected one per vertex (" + std::to_string(n_) + ")");
  for (int v : fixed_)
    if (!V.row(v).allFinite())
      throw InvalidInput("thin_plate: fixed vertex " + std::to_string(v) +
                         " has a non-finite coordinate");
  const Timer t0;
  MatX3 X = V;  // fixed rows copied exactly
  diag_.relative_residual = 0.0;
  diag_.refinement_steps = 0;
  diag_.iterations = 0;
  diag_.converged = true;
  if (!free_.empty()) {
    Eigen::MatrixXd Xf;
    if (options_.method == ThinPlateMethod::Biharmonic) {
      // rhs = −Aᵀ M⁻¹ (L x̃), x̃ = V with the free rows zeroed.
      Eigen::MatrixXd xt = V;
      for (int v : free_) xt.row(v).setZero();
      const Eigen::MatrixXd Lx = inv_mass_.asDiagonal() * (L_ * xt);
      const Eigen::MatrixXd rhs = -(A_.transpose() * Lx);
      Xf = solver_->solve(rhs);
      merge_report(diag_, solver_->last_report());
    } else {
      // y = M⁻¹ L x on y_known (their rings hold only smooth vertices).
      Eigen::MatrixXd yk(static_cast<Eigen::Index>(y_known_.size()), 3);
      {
        Eigen::MatrixXd xt = V;
        for (int v : free_) xt.row(v).setZero();
        const Eigen::MatrixXd Lx = L_ * xt;
        for (std::size_t k = 0; k < y_known_.size(); ++k)
          yk.row(static_cast<Eigen::Index>(k)) = Lx.row(y_known_[k]) * inv_mass_[y_known_[k]];
      }
      // −L_uu y_u = L_uk y_k
      const Eigen::MatrixXd yu = y_solver_->solve(Lyk_ * yk);
      merge_report(diag_, y_solver_->last_report());
      // L_ff x_f = M_f y_f − L_fs x_s  ⇔  (−L_ff) x_f = L_fs x_s − M_f y_f
      std::vector<int> slot_u(static_cast<std::size_t>(n_), -1);
      for (std::size_t k = 0; k < y_unknown_.size(); ++k) slot_u[static_cast<std::size_t>(y_unknown_[k])] = static_cast<int>(k);
      Eigen::MatrixXd rhs = Lfs_ * gather(V, fixed_);
      for (std::size_t k = 0; k < free_.size(); ++k) {
        const int v = free_[k];
        rhs.row(static_cast<Eigen::Index>(k)) -= mass_[v] * yu.row(slot_u[static_cast<std::size_t>(v)]);
      }
      Xf = solver_->solve(rhs);
      merge_report(diag_, solver_->last_report());
    }
    if (!Xf.allFinite()) throw SolverError("thin_plate: the solve produced non-finite positions");
    for (std::size_t k = 0; k < free_.size(); ++k) X.row(free_[k]) = Xf.row(static_cast<Eigen::Index>(k));
  }
  diag_.max_displacement = free_.empty() ? 0.0 : (X - V).rowwise().norm().maxCoeff();
  diag_.seconds_solve = t0.seconds();
  return X;
}

ThinPlateResult thin_plate(const Mesh& patch, const std::vector<int>& feature,
                           const ThinPlateOptions& options) {
  const Timer t0;
  ThinPlateSolver solver;
  solver.precompute(patch, feature, options);
  ThinPlateResult res;
  res.positions = solver.solve(points(patch));
  res.mesh = with_points(patch, res.positions);
  res.diagnostics = solver.diagnostics();
  res.diagnostics.seconds_total = t0.seconds();
  if (feature.empty())
    res.warnings.push_back("no feature vertex: the thin-plate equals the patch");
  const auto& d = res.diagnostics;
  if (!(d.relative_residual <= options.max_residual) || !d.converged) {
    std::ostringstream os;
    os << "the thin-plate solve reached a relative residual of " << d.relative_residual
       << " (above max_residual = " << options.max_residual << ") after " << d.refinement_steps
       << " refinement step(s)" << (d.converged ? "" : ", and the iterative solver did not converge")
       << "; try another solver or the split method";
    res.warnings.push_back(os.str());
  }
  return res;
}

ThinPlateResult thin_plate(const Mesh& patch, const SegmentResult& segmentation,
                           const ThinPlateOptions& options) {
  if (segmentation.is_feature.size() != patch.n_vertices())
    throw InvalidInput("thin_plate: the segmentation has " +
                       std::to_string(segmentation.is_feature.size()) +
                       " vertices but the patch has " + std::to_string(patch.n_vertices()));
  return thin_plate(patch, segmentation.feature, options);
}

}  // namespace blend
