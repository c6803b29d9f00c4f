#pragma once
// Internal to solvers/multigrid/: the steps of the multigrid setup that the
// solver (multigrid.cpp) and aggregation_hierarchy() share — breadth-first
// renumbering (reorder.cpp), Galerkin products (galerkin.cpp) and one
// coarsening step of smoothed aggregation (aggregation.cpp). Not installed
// API.
#include <vector>

#include "solvers/multigrid/detail_sparse.h"
#include "solvers/multigrid/multigrid.h"

namespace blend::solvers::mg_detail {

// Renumbering (reorder.cpp).

/// Breadth-first (Cuthill–McKee) ordering of the graph of a symmetric
/// matrix given by its lower triangle (compressed, sorted), component by
/// component, each started from the far end of a BFS from its lowest
/// unvisited index (a pseudo-peripheral vertex), so that neighbours get
/// nearby indices. Returns new_of_old; the components' sizes, in order, go
/// to component_sizes when given. O(nnz); the graph's full pattern (indices
/// only, a third of the full matrix) is built for the search.
std::vector<int> breadth_first_order(const SpMat& lower,
                                     std::vector<int>* component_sizes = nullptr);

/// Moves the components of a breadth-first order (contiguous, of the given
/// sizes, in order) with at most `limit` unknowns behind the others, each
/// keeping its internal order. Returns how many unknowns moved.
Index move_small_components_last(std::vector<int>& new_of_old, const std::vector<int>& sizes,
                                 int limit);

// Coarse operators (galerkin.cpp).

/// Galerkin product Pᵀ A P (A full symmetric, P in both layouts), exactly
/// symmetric: the lower triangle is computed column by column — column J
/// is Pᵀ (A p_J) restricted to rows ≥ J, with sparse accumulators on both
/// levels — and mirrored. Columns are split over `threads` threads, each
/// computed by one thread, so the result does not depend on the thread
/// count. No n × n_c intermediate (A·P) is formed.
SpMat galerkin(const SpMat& A, const SpMat& P, const RowSpMat& Pr, int threads);

/// Pᵀ A P for the smoothed prolongation P = T − ω D⁻¹ A T of near-null
/// aggregation, with P given only by rows (Pr) and T by columns: column J
/// of P is formed on the fly from t_J, with smooth_prolongation's
/// arithmetic in the same order (equal to Pr's entries bit for bit), so
/// the result equals galerkin(A, P, Pr) without a column-major copy of P.
SpMat galerkin_smoothed(const SpMat& A, const Eigen::VectorXd& inv_diag, double omega,
                        const SpMat& T, const RowSpMat& Pr, int threads);

// Smoothed aggregation (aggregation.cpp).

/// One coarsening step of smoothed aggregation. Scalar aggregation: the
/// prolongation P (T, Tr and Pr empty). Near-null space (block): the
/// tentative T (both layouts), ω and the rows Pr of P = T − ω D⁻¹ A T
/// (P itself empty; Pr empty too when ω = 0, P = T). columns() is 0 or
/// as many as A has when the coarsening stalled.
struct Coarsening {
  SpMat P, T;
  RowSpMat Tr, Pr;
  double omega = 0.0;
  Index columns() const { return T.rows() > 0 ? T.cols() : P.cols(); }
  /// P column-major, moved out (converted from Pr for the block case).
  SpMat take_prolongation();
};

/// One level of smoothed aggregation for the full symmetric A (inverse
/// diagonal and λ_max(D⁻¹A) given). Scalar (block = false): the
/// aggregates of the strength graph, filtered as AggregationOptions::filter
/// says. Block: aggregates of the nodes node_of[i] ∈ [0, n_nodes) with a
/// near-null space `null` (rows of A's unknowns); on return node_of,
/// n_nodes and null describe the coarse level. Deterministic; the smoothed
/// prolongation's rows run on `threads` threads.
Coarsening coarsen(const SpMat& A, const Eigen::VectorXd& inv_diag, double lmax,
                   const AggregationOptions& o, bool block, std::vector<int>& node_of, int& n_nodes,
                   Eigen::MatrixXd& null, int threads);

/// Throws SolverError for invalid AggregationOptions.
void check_aggregation(const AggregationOptions& o);
/// Throws SolverError for a near-null space with non-finite entries.
void check_near_null(const Eigen::MatrixXd& B);

}  // namespace blend::solvers::mg_detail
