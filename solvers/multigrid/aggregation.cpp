// Smoothed aggregation (Vaněk, Mandel, Brezina 1996): the prolongations of
// the algebraic multigrid, scalar or with a near-null space of several
// vectors, and aggregation_hierarchy() (detail_setup.h, multigrid.h).
#include <cmath>
#include <string>

#include "solvers/multigrid/detail_setup.h"

namespace blend::solvers {
namespace mg_detail {

namespace {

/// Strong-connection graph (CSR: start, adj) of a full symmetric A: j is a
/// strong neighbour of i when |a_ij| >= strength·sqrt(a_ii·a_jj).
void scalar_strength_graph(const SpMat& A, const Eigen::VectorXd& inv_diag, double strength,
                           std::vector<int>& start, std::vector<int>& adj) {
  const Index n = A.rows();
  start.assign(static_cast<std::size_t>(n) + 1, 0);
  adj.clear();
  adj.reserve(static_cast<std::size_t>(A.nonZeros()));
  for (Index j = 0; j < n; ++j) {
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      const Index i = it.row();
      if (i == j) continue;
      if (std::abs(it.value()) >= strength * std::sqrt(1.0 / (inv_diag[i] * inv_diag[j]))) {
        adj.push_back(static_cast<int>(i));
      }
    }
    start[static_cast<std::size_t>(j) + 1] = static_cast<int>(adj.size());
  }
}

/// Aggregates of a graph given in CSR form (start, adj): pass 1 seeds an
/// aggregate at every node whose neighbours are all unassigned, pass 2 lets
/// leftovers join a neighbouring pass-1 aggregate, pass 3 groups what is
/// still left. Returns the aggregate of every node; `count` gets their number.
std::vector<int> aggregates_of_graph(const std::vector<int>& start, const std::vector<int>& adj,
                                     Index n, int& count) {
  std::vector<int> agg(static_cast<std::size_t>(n), -1);
  count = 0;
  for (Index i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    bool all_free = true;
    for (int p = start[i]; p < start[i + 1] && all_free; ++p) all_free = agg[adj[p]] < 0;
    if (!all_free || start[i] == start[i + 1]) continue;
    agg[i] = count;
    for (int p = start[i]; p < start[i + 1]; ++p) agg[adj[p]] = count;
    ++count;
  }
  const std::vector<int> pass1 = agg;
  for (Index i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    for (int p = start[i]; p < start[i + 1]; ++p) {
      if (pass1[adj[p]] >= 0) {
        agg[i] = pass1[adj[p]];
        break;
      }
    }
  }
  for (Index i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    agg[i] = count;
    for (int p = start[i]; p < start[i + 1]; ++p) {
      if (agg[adj[p]] < 0) agg[adj[p]] = count;
    }
    ++count;
  }
  return agg;
}

/// The filtered matrix of smoothed aggregation (Vaněk, Mandel, Brezina
/// 1996): A with every off-diagonal entry that is not a strong negative
/// coupling (−a_ij >= strength·sqrt(a_ii·a_jj)) moved onto the diagonal,
/// so its row sums, hence A·1, are A's. For a cotangent Laplacian this
/// drops the positive weights of obtuse triangles, which otherwise enter
/// the aggregates and the smoothed prolongation with the wrong sign and
/// make the iteration count grow with the mesh size (docs/multigrid.md).
/// Returns an empty matrix when a
/// filtered diagonal entry is not positive (A far from an M-matrix): the
/// caller then uses A.
SpMat filtered_matrix(const SpMat& A, const Eigen::VectorXd& inv_diag, double strength) {
  const Index n = A.rows();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<std::size_t>(A.nonZeros()));
  for (Index j = 0; j < n; ++j) {
    double diag = 0.0, lumped = 0.0;
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      const Index i = it.row();
      if (i == j) {
        diag = it.value();
      } else if (-it.value() >= strength * std::sqrt(1.0 / (inv_diag[i] * inv_diag[j]))) {
        t.emplace_back(static_cast<int>(i), static_cast<int>(j), it.value());
      } else {
        lumped += it.value();
      }
    }
    const double d = diag + lumped;
    if (!(d > 0.0) || !std::isfinite(d)) return SpMat();
    t.emplace_back(static_cast<int>(j), static_cast<int>(j), d);
  }
  SpMat F(n, n);
  F.setFromTriplets(t.begin(), t.end());
  return F;
}

/// Smoothed-aggregation prolongation of one level (full symmetric A). With
/// AggregationOptions::filter the aggregates and the prolongation smoother
/// use filtered_matrix(A) (when it exists).
SpMat aggregate(const SpMat& A0, const Eigen::VectorXd& inv_diag0, double lmax0,
                const AggregationOptions& o) {
  SpMat AF;
  Eigen::VectorXd dF;
  double lF = 0.0;
  if (o.filter) take(AF, filtered_matrix(A0, inv_diag0, o.strength));
  const bool f = AF.rows() > 0;  // empty: no filtered matrix (or no unknowns)
  if (f) {
    dF = diagonal(AF).cwiseInverse();
    lF = lambda_max_jacobi(AF, dF);
  }
  const SpMat& A = f ? AF : A0;
  const Eigen::VectorXd& inv_diag = f ? dF : inv_diag0;
  const double lmax = f ? lF : lmax0;
  const Index n = A.rows();
  std::vector<int> start, adj;
  // Filtered, every off-diagonal entry left is a strong coupling.
  scalar_strength_graph(A, inv_diag, f ? 0.0 : o.strength, start, adj);
  int count = 0;
  const std::vector<int> agg = aggregates_of_graph(start, adj, n, count);
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) t.emplace_back(static_cast<int>(i), agg[i], 1.0);
  SpMat T(n, count);
  T.setFromTriplets(t.begin(), t.end());
  if (o.prolongation_damping == 0.0) return T;
  const double omega = o.prolongation_damping / lmax;
  SpMat DAT = inv_diag.asDiagonal() * SpMat(A * T);
  SpMat P = T - omega * DAT;
  P.prune(0.0);
  P.makeCompressed();
  return P;
}

/// The smoothed prolongation P = T − ω D⁻¹ A T, row by row (A full
/// symmetric, so its column i is row i; T given by rows, with at most a few
/// entries per row). Rows are split over `threads` threads; each row is
/// computed by one thread with the same arithmetic, so P does not depend on
/// the thread count.
RowSpMat smooth_prolongation(const SpMat& A, const Eigen::VectorXd& inv_diag, double omega,
                             const RowSpMat& Tr, int threads) {
  const Index n = A.rows(), nc = Tr.cols();
  return assemble_lines<RowSpMat>(n, nc, threads, [&](Index s, Index e, SparseLines& out) {
    SparseAccumulator acc(nc);
    for (Index i = s; i < e; ++i) {
      acc.start(i);
      const double w = -omega * inv_diag[i];
      for (SpMat::InnerIterator a(A, i); a; ++a)
        for (RowSpMat::InnerIterator q(Tr, a.row()); q; ++q)
          acc.add(q.col(), w * a.value() * q.value());
      for (RowSpMat::InnerIterator q(Tr, i); q; ++q) acc.add(q.col(), q.value());
      acc.emit(out, true);
    }
  });
}

/// The tentative prolongation T of one level of smoothed aggregation with a
/// near-null space of several vectors (Vaněk, Mandel, Brezina 1996). The
/// unknowns are grouped into nodes (node_of[i] in [0, n_nodes)); aggregates
/// of nodes come from the strength graph of the node blocks (Frobenius
/// norms; one unknown per node gives the scalar test). Each aggregate's rows of `null` (m × k) are
/// orthonormalised by Gram–Schmidt in column order (twice, for rounding) —
/// a column whose remainder is at most `null_tolerance` of its norm there
/// adds no coarse unknown — giving the tentative prolongation's
/// columns; the coefficients R (kept × k) are the coarse near-null rows. On
/// return node_of, n_nodes and null describe the coarse level. The smoothed
/// prolongation is P = T − ω D⁻¹ A T (smooth_prolongation).
SpMat tentative_block(const SpMat& A, const Eigen::VectorXd& inv_diag,
                      const AggregationOptions& o, std::vector<int>& node_of, int& n_nodes,
                      Eigen::MatrixXd& null) {
  const Index n = A.rows();
  const Index k = null.cols();
  // Unknowns of every node (CSR, ascending).
  std::vector<int> nstart(static_cast<std::size_t>(n_nodes) + 1, 0),
      ndofs(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) ++nstart[static_cast<std::size_t>(node_of[i]) + 1];
  for (int a = 0; a < n_nodes; ++a) nstart[a + 1] += nstart[a];
  {
    std::vector<int> fill(nstart.begin(), nstart.end() - 1);
    for (Index i = 0; i < n; ++i)
      ndofs[static_cast<std::size_t>(fill[node_of[i]]++)] = static_cast<int>(i);
  }
  // Strength graph of the nodes.
  std::vector<int> start(static_cast<std::size_t>(n_nodes) + 1, 0), adj;
  adj.reserve(static_cast<std::size_t>(A.nonZeros() / std::max<Index>(1, n / n_nodes)));
  if (n_nodes == n) {  // one unknown per node (node_of is then the identity)
    scalar_strength_graph(A, inv_diag, o.strength, start, adj);
  } else {
    std::vector<std::vector<std::pair<int, double>>> blocks(static_cast<std::size_t>(n_nodes));
    std::vector<double> self(static_cast<std::size_t>(n_nodes), 0.0);
    std::vector<std::pair<int, double>> acc;
    for (int J = 0; J < n_nodes; ++J) {
      acc.clear();
      for (int q = nstart[J]; q < nstart[J + 1]; ++q) {
        for (SpMat::InnerIterator it(A, ndofs[q]); it; ++it) {
          acc.emplace_back(node_of[it.row()], it.value() * it.value());
        }
      }
      std::sort(acc.begin(), acc.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      auto& out = blocks[static_cast<std::size_t>(J)];
      for (const auto& [I, v] : acc) {
        if (!out.empty() && out.back().first == I) out.back().second += v;
        else out.emplace_back(I, v);
      }
      for (auto& [I, v] : out) {
        v = std::sqrt(v);
        if (I == J) self[static_cast<std::size_t>(J)] = v;
      }
    }
    for (int J = 0; J < n_nodes; ++J) {
      for (const auto& [I, v] : blocks[static_cast<std::size_t>(J)]) {
        if (I != J && v >= o.strength * std::sqrt(self[static_cast<std::size_t>(I)] *
                                                  self[static_cast<std::size_t>(J)])) {
          adj.push_back(I);
        }
      }
      start[static_cast<std::size_t>(J) + 1] = static_cast<int>(adj.size());
    }
  }
  int count = 0;
  const std::vector<int> agg = aggregates_of_graph(start, adj, n_nodes, count);
  // Unknowns of every aggregate, ascending.
  std::vector<int> astart(static_cast<std::size_t>(count) + 1, 0),
      adofs(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) ++astart[static_cast<std::size_t>(agg[node_of[i]]) + 1];
  for (int a = 0; a < count; ++a) astart[a + 1] += astart[a];
  {
    std::vector<int> fill(astart.begin(), astart.end() - 1);
    for (Index i = 0; i < n; ++i)
      adofs[static_cast<std::size_t>(fill[agg[node_of[i]]]++)] = static_cast<int>(i);
  }
  // Tentative prolongation by local Gram–Schmidt.
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<std::size_t>(n * std::min<Index>(k, 4)));
  std::vector<int> coarse_node;
  int coarse_nodes = 0;
  std::vector<Eigen::VectorXd> coarse_rows;
  Eigen::MatrixXd Bm, Qm;
  for (int a = 0; a < count; ++a) {
    const int m = astart[a + 1] - astart[a];
    Bm.resize(m, k);
    for (int r = 0; r < m; ++r)
      Bm.row(r) = null.row(adofs[static_cast<std::size_t>(astart[a] + r)]);
    Qm.resize(m, std::min<Index>(k, m));
    Eigen::MatrixXd R = Eigen::MatrixXd::Zero(std::min<Index>(k, m), k);
    int kept = 0;
    for (Index c = 0; c < k; ++c) {
      Eigen::VectorXd v = Bm.col(c);
      const double scale = v.norm();
      for (int pass = 0; pass < 2; ++pass) {
        for (int q = 0; q < kept; ++q) {
          const double r = Qm.col(q).dot(v);
          R(q, c) += r;
          v -= r * Qm.col(q);
        }
      }
      const double rem = v.norm();
      if (kept < m && scale > 0.0 && rem > o.null_tolerance * scale) {
        Qm.col(kept) = v / rem;
        R(kept, c) = rem;
        ++kept;
      }
    }
    // Coarse nodes are the aggregates that keep a vector, numbered compactly.
    const int node = kept > 0 ? coarse_nodes++ : -1;
    for (int q = 0; q < kept; ++q) {
      const int col = static_cast<int>(coarse_node.size());
      coarse_node.push_back(node);
      coarse_rows.emplace_back(R.row(q).transpose());
      for (int r = 0; r < m; ++r) {
        if (Qm(r, q) != 0.0)
          t.emplace_back(adofs[static_cast<std::size_t>(astart[a] + r)], col, Qm(r, q));
      }
    }
  }
  const Index nc = static_cast<Index>(coarse_node.size());
  SpMat T(n, nc);
  T.setFromTriplets(t.begin(), t.end());
  node_of = std::move(coarse_node);
  n_nodes = coarse_nodes;
  null.resize(nc, k);
  for (Index c = 0; c < nc; ++c) null.row(c) = coarse_rows[static_cast<std::size_t>(c)].transpose();
  return T;
}

}  // namespace

SpMat Coarsening::take_prolongation() {
  SpMat out;
  if (T.rows() == 0) {
    out.swap(P);
  } else if (Pr.rows() > 0) {
    take(out, SpMat(Pr));
  } else {
    out.swap(T);
  }
  return out;
}

Coarsening coarsen(const SpMat& A, const Eigen::VectorXd& inv_diag, double lmax,
                   const AggregationOptions& o, bool block, std::vector<int>& node_of, int& n_nodes,
                   Eigen::MatrixXd& null, int threads) {
  Coarsening c;
  if (!block) {
    take(c.P, aggregate(A, inv_diag, lmax, o));
    return c;
  }
  take(c.T, tentative_block(A, inv_diag, o, node_of, n_nodes, null));
  c.T.makeCompressed();
  c.Tr = c.T;
  c.omega = o.prolongation_damping / lmax;
  if (o.prolongation_damping != 0.0)
    take(c.Pr, smooth_prolongation(A, inv_diag, c.omega, c.Tr, threads));
  return c;
}

void check_aggregation(const AggregationOptions& o) {
  if (!std::isfinite(o.strength) || o.strength < 0.0 || o.strength >= 1.0) {
    throw SolverError("AggregationOptions: strength must be in [0, 1), got " +
                      std::to_string(o.strength));
  }
  if (o.coarse_size < 1) throw SolverError("AggregationOptions: coarse_size must be >= 1");
  if (o.max_levels < 1) throw SolverError("AggregationOptions: max_levels must be >= 1");
  if (!std::isfinite(o.prolongation_damping) || o.prolongation_damping < 0.0 ||
      o.prolongation_damping >= 2.0) {
    throw SolverError("AggregationOptions: prolongation_damping must be in [0, 2)");
  }
  if (!std::isfinite(o.null_tolerance) || o.null_tolerance < 0.0 || o.null_tolerance >= 1.0) {
    throw SolverError("AggregationOptions: null_tolerance must be in [0, 1)");
  }
}

void check_near_null(const Eigen::MatrixXd& B) {
  if (B.size() > 0 && !B.allFinite()) throw SolverError("near-null space has non-finite entries");
}

}  // namespace mg_detail

using mg_detail::Index;
using mg_detail::RowSpMat;

MultigridHierarchy aggregation_hierarchy(const SpMat& A, const AggregationOptions& options) {
  return aggregation_hierarchy(A, Eigen::MatrixXd(), options);
}

MultigridHierarchy aggregation_hierarchy(const SpMat& A, const Eigen::MatrixXd& near_null,
                                         const AggregationOptions& options) {
  mg_detail::check_aggregation(options);
  mg_detail::check_near_null(near_null);
  if (A.rows() != A.cols()) throw SolverError("aggregation_hierarchy: matrix is not square");
  const bool block = near_null.size() > 0;
  if (block && near_null.rows() != A.rows()) {
    throw SolverError("aggregation_hierarchy: near-null space has " +
                      std::to_string(near_null.rows()) + " rows for " + std::to_string(A.rows()) +
                      " unknowns");
  }
  SpMat lower = A.triangularView<Eigen::Lower>();
  lower.makeCompressed();
  SpMat Al = mg_detail::full_from_lower(lower, {}, 1);
  Eigen::MatrixXd null = near_null;
  std::vector<int> node_of(static_cast<std::size_t>(A.rows()));
  for (Index i = 0; i < A.rows(); ++i) node_of[static_cast<std::size_t>(i)] = static_cast<int>(i);
  int n_nodes = static_cast<int>(A.rows());
  MultigridHierarchy h;
  while (Al.rows() > options.coarse_size && h.levels() < options.max_levels) {
    const Eigen::VectorXd d = mg_detail::diagonal(Al);
    if (!(d.minCoeff() > 0.0)) throw SolverError("aggregation_hierarchy: non-positive diagonal");
    const Eigen::VectorXd inv_diag = d.cwiseInverse();
    SpMat P = mg_detail::coarsen(Al, inv_diag, mg_detail::lambda_max_jacobi(Al, inv_diag), options,
                                 block, node_of, n_nodes, null, 1)
                  .take_prolongation();
    if (P.cols() == 0 || P.cols() >= Al.rows()) break;  // coarsening stalled
    mg_detail::take(Al, mg_detail::galerkin(Al, P, RowSpMat(P), 1));
    h.prolongations.emplace_back().swap(P);
  }
  return h;
}

Eigen::MatrixXd polynomial_near_null(const Eigen::MatrixXd& points, int degree) {
  if (degree != 1 && degree != 2) {
    throw SolverError("polynomial_near_null: degree must be 1 or 2, got " + std::to_string(degree));
  }
  if (!points.allFinite()) throw SolverError("polynomial_near_null: non-finite point");
  const Index n = points.rows(), d = points.cols();
  Eigen::MatrixXd c = points;
  if (n > 0) {
    c.rowwise() -= c.colwise().mean();
    const double extent = c.cwiseAbs().maxCoeff();
    if (extent > 0.0) c /= extent;
  }
  const Index k = 1 + d + (degree == 2 ? d * (d + 1) / 2 : 0);
  Eigen::MatrixXd B(n, k);
  B.col(0).setOnes();
  B.middleCols(1, d) = c;
  Index q = 1 + d;
  if (degree == 2) {
    for (Index a = 0; a < d; ++a) B.col(q++) = c.col(a).cwiseProduct(c.col(a));
    for (Index a = 0; a < d; ++a)
      for (Index b = a + 1; b < d; ++b) B.col(q++) = c.col(a).cwiseProduct(c.col(b));
  }
  return B;
}

}  // namespace blend::solvers
