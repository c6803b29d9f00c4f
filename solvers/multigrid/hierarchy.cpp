// Multigrid hierarchies handed to the solver: validation and Dirichlet
// constraints by restriction (multigrid.h).
#include <string>

#include "solvers/multigrid/detail_sparse.h"
#include "solvers/multigrid/multigrid.h"

namespace blend::solvers {

using mg_detail::Index;

void MultigridHierarchy::validate() const {
  for (std::size_t l = 0; l < prolongations.size(); ++l) {
    const SpMat& P = prolongations[l];
    if (l + 1 < prolongations.size() && P.cols() != prolongations[l + 1].rows()) {
      throw SolverError("MultigridHierarchy: prolongation " + std::to_string(l) + " has " +
                        std::to_string(P.cols()) + " columns but prolongation " +
                        std::to_string(l + 1) + " has " +
                        std::to_string(prolongations[l + 1].rows()) + " rows");
    }
    if (P.cols() == 0 || P.rows() == 0) {
      throw SolverError("MultigridHierarchy: prolongation " + std::to_string(l) + " is empty");
    }
    for (Index k = 0; k < P.outerSize(); ++k) {
      for (SpMat::InnerIterator it(P, k); it; ++it) {
        if (!std::isfinite(it.value())) {
          throw SolverError("MultigridHierarchy: prolongation " + std::to_string(l) +
                            " has a non-finite entry");
        }
      }
    }
  }
}

MultigridHierarchy restrict_hierarchy(const MultigridHierarchy& hierarchy,
                                      const std::vector<int>& free) {
  hierarchy.validate();
  const Index n = hierarchy.fine_size();
  std::vector<char> seen(static_cast<std::size_t>(n), 0);
  for (int i : free) {
    if (i < 0 || i >= n) {
      throw SolverError("restrict_hierarchy: free index " + std::to_string(i) +
                        " out of range [0, " + std::to_string(n) + ")");
    }
    if (seen[static_cast<std::size_t>(i)]++) {
      throw SolverError("restrict_hierarchy: free index " + std::to_string(i) + " repeated");
    }
  }
  MultigridHierarchy out;
  std::vector<int> rows = free;
  for (const SpMat& P : hierarchy.prolongations) {
    // A coarse unknown injected from a removed (fixed) fine unknown — a unit
    // weight in a removed row, as for decimation survivors — is fixed too
    // (coarse Dirichlet condition); one without support in the kept rows is
    // dropped as well. Every kept injected unknown keeps its own unit row,
    // so the restricted P keeps full column rank.
    std::vector<char> kept_row(static_cast<std::size_t>(P.rows()), 0);
    for (int i : rows) kept_row[static_cast<std::size_t>(i)] = 1;
    std::vector<char> fixed_col(static_cast<std::size_t>(P.cols()), 0);
    for (Index j = 0; j < P.outerSize(); ++j) {
      for (SpMat::InnerIterator it(P, j); it; ++it) {
        if (!kept_row[static_cast<std::size_t>(it.row())] && it.value() >= 1.0 - 1e-9) {
          fixed_col[static_cast<std::size_t>(j)] = 1;
        }
      }
    }
    SpMat R = mg_detail::select_rows(P, rows);
    R.prune(0.0);
    std::vector<int> keep;
    std::vector<int> remap(static_cast<std::size_t>(R.cols()), -1);
    for (Index j = 0; j < R.cols(); ++j) {
      if (R.col(j).nonZeros() > 0 && !fixed_col[static_cast<std::size_t>(j)]) {
        remap[static_cast<std::size_t>(j)] = static_cast<int>(keep.size());
        keep.push_back(static_cast<int>(j));
      }
    }
    if (keep.empty()) break;  // nothing left to coarsen onto
    std::vector<Eigen::Triplet<double>> t;
    for (Index j = 0; j < R.cols(); ++j) {
      const int c = remap[static_cast<std::size_t>(j)];
      if (c < 0) continue;
      for (SpMat::InnerIterator it(R, j); it; ++it) {
        t.emplace_back(static_cast<int>(it.row()), c, it.value());
      }
    }
    SpMat Pk(R.rows(), static_cast<Index>(keep.size()));
    Pk.setFromTriplets(t.begin(), t.end());
    out.prolongations.emplace_back().swap(Pk);
    rows = std::move(keep);
  }
  return out;
}

}  // namespace blend::solvers
