#pragma once
// Internal to solvers/multigrid/: the sparse building blocks of the
// multigrid setup — huge-page advice for large arrays, storage swaps, a
// sparse accumulator, parallel assembly of compressed matrices line by line,
// and the full symmetric matrix of a lower triangle. Not installed API.
#include <algorithm>
#include <cstddef>
#include <vector>

#include "solvers/common/parallel.h"
#include "solvers/linear/spd_solver_base.h"

namespace blend::solvers::mg_detail {

using RowSpMat = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using Index = Eigen::Index;

/// Asks the kernel for transparent huge pages on [p, p + bytes) before it is
/// first written (the whole 2 MB pages inside it; madvise mode of THP). The
/// large arrays of a multi-million-unknown setup otherwise fault 4 KB at a
/// time, which on virtual machines dominates the setup of the largest
/// systems (docs/multigrid.md). A hint: failure is ignored.
void advise_huge_pages(void* p, std::size_t bytes);

/// advise_huge_pages for the index and value arrays of a compressed matrix
/// just sized by resizeNonZeros (not yet written).
template <class Matrix>
void advise_huge_pages(Matrix& M) {
  advise_huge_pages(M.innerIndexPtr(), static_cast<std::size_t>(M.nonZeros()) * sizeof(int));
  advise_huge_pages(M.valuePtr(), static_cast<std::size_t>(M.nonZeros()) * sizeof(double));
}

/// dst = src for a sparse matrix returned by value, without the deep copy
/// that Eigen 3.4's SparseMatrix makes on assignment (it has no move
/// assignment; std::move copies too): the storage is swapped in.
template <class Matrix>
void take(Matrix& dst, Matrix&& src) {
  dst.swap(src);
}

/// The unknowns [first, first + count) of a renumbering new_of_old
/// (identity when empty), as indices from 0; -1 for the others.
struct KeptRange {
  const std::vector<int>& new_of_old;
  Index first = 0;
  Index count = 0;
  int operator()(Index i) const {
    const Index k = (new_of_old.empty() ? i : new_of_old[static_cast<std::size_t>(i)]) - first;
    return k >= 0 && k < count ? static_cast<int>(k) : -1;
  }
};

/// Column starts (count + 1 entries) of the full symmetric matrix of a
/// lower triangle (compressed), its columns renumbered as `keep`: every
/// entry with both ends kept counts in its column, an off-diagonal one in
/// its row's column too.
std::vector<int> full_column_starts(const SpMat& lower, const KeptRange& keep);

/// The full symmetric matrix of a lower triangle (compressed, sorted),
/// renumbered as new_of_old (identity when empty): P A Pᵀ in one scatter,
/// without the unpermuted full matrix (which for a million fill unknowns is
/// hundreds of MB more at the setup's start). Counts per column, scatters
/// every entry and its mirror, then sorts the columns on `threads` threads
/// (already sorted without a renumbering). With count >= 0 only the new
/// unknowns [first, first + count) are kept (a diagonal block; for a
/// block-diagonal A split along its components nothing else is lost).
SpMat full_from_lower(const SpMat& lower, const std::vector<int>& new_of_old, int threads,
                      Index first = 0, Index count = -1);

/// The diagonal of A (zero where absent).
Eigen::VectorXd diagonal(const SpMat& A);

/// Upper estimate of λ_max(D⁻¹A) for symmetric A with positive diagonal:
/// 1.1 × a 20-step power-iteration Rayleigh quotient, capped by Gershgorin.
double lambda_max_jacobi(const SpMat& A, const Eigen::VectorXd& inv_diag);

/// Rows `rows` of P (in that order).
SpMat select_rows(const SpMat& P, const std::vector<int>& rows);

/// Lines (columns of a SpMat, rows of a RowSpMat) of a sparse matrix under
/// construction: the entry count of each line, then its indices and values.
struct SparseLines {
  std::vector<int> counts, index;
  std::vector<double> value;
};

/// Sparse accumulator over [0, size) for one line at a time: add() sums
/// per index; emit() appends the touched indices in increasing order with
/// their sums (exact zeros dropped when asked) as the next line.
class SparseAccumulator {
 public:
  explicit SparseAccumulator(Index size)
      : value_(static_cast<std::size_t>(size)), mark_(static_cast<std::size_t>(size), -1) {}
  void start(Index line) {
    line_ = line;
    list_.clear();
  }
  void add(Index i, double v) {
    const auto u = static_cast<std::size_t>(i);
    if (mark_[u] != line_) {
      mark_[u] = line_;
      value_[u] = 0.0;
      list_.push_back(static_cast<int>(i));
    }
    value_[u] += v;
  }
  const std::vector<int>& touched() const { return list_; }
  /// The touched indices, sorted increasingly (in place).
  const std::vector<int>& sorted_touched() {
    std::sort(list_.begin(), list_.end());
    return list_;
  }
  double value(int i) const { return value_[static_cast<std::size_t>(i)]; }
  void emit(SparseLines& out, bool drop_zeros) {
    std::sort(list_.begin(), list_.end());
    int count = 0;
    for (int i : list_) {
      const double v = value(i);
      if (drop_zeros && v == 0.0) continue;
      out.index.push_back(i);
      out.value.push_back(v);
      ++count;
    }
    out.counts.push_back(count);
  }

 private:
  std::vector<double> value_;
  std::vector<Index> mark_;
  std::vector<int> list_;
  Index line_ = -1;
};

/// A compressed sparse matrix (SpMat: lines are columns; RowSpMat: rows)
/// with `lines` lines of length `width`, where chunk(s, e, out) appends lines
/// [s, e) to `out` (SparseLines). The lines are cut into up to `threads`
/// contiguous parts of at least two lines, one per parallel block, and the
/// parts are concatenated in order; each line is computed by one thread, so
/// the matrix does not depend on the thread count.
template <class Matrix, class Chunk>
Matrix assemble_lines(Index lines, Index width, int threads, Chunk&& chunk) {
  const int parts = static_cast<int>(std::max<Index>(1, std::min<Index>(threads, lines / 2)));
  std::vector<SparseLines> part(static_cast<std::size_t>(parts));
  parallel_blocks(parts, part.size(), [&](std::size_t t) {
    const auto i = static_cast<Index>(t);
    chunk(lines * i / parts, lines * (i + 1) / parts, part[t]);
  });
  Index nnz = 0;
  for (const SparseLines& p : part) nnz += static_cast<Index>(p.index.size());
  Matrix M = Matrix::IsRowMajor ? Matrix(lines, width) : Matrix(width, lines);
  M.resizeNonZeros(nnz);
  advise_huge_pages(M);
  int* outer = M.outerIndexPtr();
  Index line = 0, pos = 0;
  outer[0] = 0;
  for (const SparseLines& p : part) {
    for (int cnt : p.counts) {
      outer[line + 1] = outer[line] + cnt;
      ++line;
    }
    std::copy(p.index.begin(), p.index.end(), M.innerIndexPtr() + pos);
    std::copy(p.value.begin(), p.value.end(), M.valuePtr() + pos);
    pos += static_cast<Index>(p.index.size());
  }
  return M;
}

}  // namespace blend::solvers::mg_detail
