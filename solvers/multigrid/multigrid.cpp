#include "solvers/multigrid/multigrid.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>

#include <sys/mman.h>

#include "solvers/linear/cholmod_solver.h"

namespace blend::solvers {

namespace {

using RowSpMat = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using Index = Eigen::Index;

// ---- a tiny fork-join pool ---------------------------------------------------

/// Runs f(begin, end) over [0, n) split into `threads` contiguous chunks; the
/// calling thread takes chunk 0. Chunks depend only on (n, threads), and the
/// kernels compute every row independently, so results do not depend on it.
class Pool {
 public:
  int threads() const { return threads_; }
  explicit Pool(int threads) : threads_(std::max(1, threads)) {
    for (int t = 1; t < threads_; ++t) workers_.emplace_back([this, t] { loop(t); });
  }
  ~Pool() {
    {
      std::lock_guard<std::mutex> lk(m_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& w : workers_) w.join();
  }
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;

  template <class F>
  void run(Index n, bool parallel, F&& f) {
    if (!parallel || threads_ == 1 || n < 2 * threads_) {
      f(Index{0}, n);
      return;
    }
    auto thunk = [](void* ctx, Index b, Index e) { (*static_cast<F*>(ctx))(b, e); };
    {
      std::lock_guard<std::mutex> lk(m_);
      ctx_ = &f;
      fn_ = thunk;
      n_ = n;
      pending_ = threads_ - 1;
      ++generation_;
    }
    wake_.notify_all();
    f(Index{0}, n / threads_);
    std::unique_lock<std::mutex> lk(m_);
    done_.wait(lk, [this] { return pending_ == 0; });
  }

 private:
  void loop(int t) {
    std::uint64_t seen = 0;
    for (;;) {
      void* ctx = nullptr;
      void (*fn)(void*, Index, Index) = nullptr;
      Index n = 0;
      {
        std::unique_lock<std::mutex> lk(m_);
        wake_.wait(lk, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        ctx = ctx_;
        fn = fn_;
        n = n_;
      }
      fn(ctx, n * t / threads_, n * (t + 1) / threads_);
      {
        std::lock_guard<std::mutex> lk(m_);
        if (--pending_ == 0) done_.notify_one();
      }
    }
  }

  int threads_;
  std::vector<std::thread> workers_;
  std::mutex m_;
  std::condition_variable wake_, done_;
  void* ctx_ = nullptr;
  void (*fn_)(void*, Index, Index) = nullptr;
  Index n_ = 0;
  int pending_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
};

// ---- sparse helpers ------------------------------------------------------------

/// Asks the kernel for transparent huge pages on [p, p + bytes) before it is
/// first written (the whole 2 MB pages inside it; madvise mode of THP). The
/// large arrays of a multi-million-unknown setup otherwise fault 4 KB at a
/// time, which on virtual machines dominated the 4M setup
/// (docs/multigrid.md). A hint: failure is ignored.
void advise_huge_pages(void* p, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (bytes < 4 * kHuge) return;
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t first = (a + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t last = (a + bytes) & ~(kHuge - 1);
  if (last > first) (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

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
std::vector<int> full_column_starts(const SpMat& lower, const KeptRange& keep) {
  const int* lo = lower.outerIndexPtr();
  const int* li = lower.innerIndexPtr();
  std::vector<int> starts(static_cast<std::size_t>(keep.count) + 1, 0);
  for (Index j = 0; j < lower.cols(); ++j) {
    const int cj = keep(j);
    if (cj < 0) continue;
    for (int p = lo[j]; p < lo[j + 1]; ++p) {
      const int ri = keep(li[p]);
      if (ri < 0) continue;
      ++starts[static_cast<std::size_t>(cj) + 1];
      if (li[p] != j) ++starts[static_cast<std::size_t>(ri) + 1];
    }
  }
  for (Index j = 0; j < keep.count; ++j) starts[static_cast<std::size_t>(j) + 1] += starts[static_cast<std::size_t>(j)];
  return starts;
}

/// The full symmetric matrix of a lower triangle (compressed, sorted),
/// renumbered as new_of_old (identity when empty): P A Pᵀ in one scatter,
/// without the unpermuted full matrix (which at 1M fill unknowns is 230 MB
/// more at the setup's start). Counts per column, scatters every entry and
/// its mirror, then sorts the columns on the pool (already sorted without
/// a renumbering). With count >= 0 only the new unknowns [first, first +
/// count) are kept (a diagonal block; for a block-diagonal A split along
/// its components nothing else is lost).
SpMat full_from_lower(const SpMat& lower, const std::vector<int>& new_of_old, Pool& pool,
                      bool parallel, Index first = 0, Index count = -1) {
  const KeptRange keep{new_of_old, first, count >= 0 ? count : lower.cols()};
  const Index n = keep.count;
  const bool renumber = !new_of_old.empty();
  const int* lo = lower.outerIndexPtr();
  const int* li = lower.innerIndexPtr();
  const double* lv = lower.valuePtr();
  SpMat F(n, n);
  std::vector<int> pos = full_column_starts(lower, keep);
  F.resizeNonZeros(pos.back());
  advise_huge_pages(F);
  int* outer = F.outerIndexPtr();
  int* inner = F.innerIndexPtr();
  double* val = F.valuePtr();
  std::copy(pos.begin(), pos.end(), outer);
  for (Index j = 0; j < lower.cols(); ++j) {
    const int cj = keep(j);
    if (cj < 0) continue;
    for (int p = lo[j]; p < lo[j + 1]; ++p) {
      const int ri = keep(li[p]);
      if (ri < 0) continue;
      int& q = pos[static_cast<std::size_t>(cj)];
      inner[q] = ri;
      val[q++] = lv[p];
      if (li[p] != j) {
        int& m = pos[static_cast<std::size_t>(ri)];
        inner[m] = cj;
        val[m++] = lv[p];
      }
    }
  }
  if (renumber) {
    pool.run(n, parallel, [&](Index s, Index e) {
      std::vector<std::pair<int, double>> col;
      for (Index j = s; j < e; ++j) {
        col.clear();
        for (int p = outer[j]; p < outer[j + 1]; ++p) col.emplace_back(inner[p], val[p]);
        std::sort(col.begin(), col.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        int q = outer[j];
        for (const auto& [r, v] : col) {
          inner[q] = r;
          val[q++] = v;
        }
      }
    });
  }
  return F;
}

/// Breadth-first (Cuthill–McKee) ordering of the graph of a symmetric
/// matrix given by its lower triangle (compressed, sorted), component by
/// component, each started from the far end of a BFS from its lowest
/// unvisited index (a pseudo-peripheral vertex), so that neighbours get
/// nearby indices. Returns new_of_old. O(nnz); the graph's full pattern
/// (indices only, a third of the full matrix) is built for the search.
std::vector<int> breadth_first_order(const SpMat& lower, std::vector<int>* component_sizes = nullptr) {
  const Index n = lower.rows();
  const std::vector<int> outer_v = full_column_starts(lower, KeptRange{{}, 0, n});
  std::vector<int> inner_v(static_cast<std::size_t>(outer_v.back()));
  {
    const int* lo = lower.outerIndexPtr();
    const int* li = lower.innerIndexPtr();
    std::vector<int> pos(outer_v.begin(), outer_v.end() - 1);
    // Column j: its mirrored entries (rows < j, met in increasing order)
    // before its own (rows >= j): sorted, as the full matrix's column.
    for (Index j = 0; j < n; ++j)
      for (int p = lo[j]; p < lo[j + 1]; ++p) {
        inner_v[static_cast<std::size_t>(pos[static_cast<std::size_t>(j)]++)] = li[p];
        if (li[p] != j) inner_v[static_cast<std::size_t>(pos[static_cast<std::size_t>(li[p])]++)] = static_cast<int>(j);
      }
  }
  const int* outer = outer_v.data();
  const int* inner = inner_v.data();
  std::vector<int> new_of_old(static_cast<std::size_t>(n), -1), queue;
  std::vector<int> seen(static_cast<std::size_t>(n), -1);
  queue.reserve(static_cast<std::size_t>(n));
  auto bfs = [&](int start, int stamp, bool assign) {
    std::size_t head = queue.size();
    const std::size_t first = head;
    queue.push_back(start);
    seen[static_cast<std::size_t>(start)] = stamp;
    while (head < queue.size()) {
      const int v = queue[head++];
      for (int p = outer[v]; p < outer[v + 1]; ++p) {
        const int w = inner[p];
        if (seen[static_cast<std::size_t>(w)] == stamp) continue;
        seen[static_cast<std::size_t>(w)] = stamp;
        queue.push_back(w);
      }
    }
    const int last = queue.back();
    if (!assign) queue.resize(first);
    return last;
  };
  int next = 0;
  for (Index s = 0; s < n; ++s) {
    if (new_of_old[static_cast<std::size_t>(s)] >= 0) continue;
    const std::size_t first = queue.size();
    const int far = bfs(static_cast<int>(s), 2 * static_cast<int>(s), false);
    bfs(far, 2 * static_cast<int>(s) + 1, true);
    for (std::size_t q = first; q < queue.size(); ++q)
      new_of_old[static_cast<std::size_t>(queue[q])] = next++;
    if (component_sizes) component_sizes->push_back(static_cast<int>(queue.size() - first));
  }
  return new_of_old;
}

/// Moves the components of a breadth-first order (contiguous, of the given
/// sizes, in order) with at most `limit` unknowns behind the others, each
/// keeping its internal order. Returns how many unknowns moved.
Index move_small_components_last(std::vector<int>& new_of_old, const std::vector<int>& sizes,
                                 int limit) {
  const std::size_t m = sizes.size();
  std::vector<int> start(m), target(m);
  Index large = 0, small = 0;
  for (std::size_t c = 0, s = 0; c < m; s += static_cast<std::size_t>(sizes[c]), ++c) {
    start[c] = static_cast<int>(s);
    if (sizes[c] > limit) large += sizes[c];
  }
  Index next_large = 0, next_small = large;
  for (std::size_t c = 0; c < m; ++c) {
    if (sizes[c] > limit) {
      target[c] = static_cast<int>(next_large);
      next_large += sizes[c];
    } else {
      target[c] = static_cast<int>(next_small);
      next_small += sizes[c];
      small += sizes[c];
    }
  }
  if (small == 0) return 0;
  std::vector<int> component_of(new_of_old.size());
  for (std::size_t c = 0; c < m; ++c)
    std::fill_n(component_of.begin() + start[c], sizes[c], static_cast<int>(c));
  for (int& v : new_of_old) {
    const int c = component_of[static_cast<std::size_t>(v)];
    v = target[static_cast<std::size_t>(c)] + (v - start[static_cast<std::size_t>(c)]);
  }
  return small;
}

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
/// [s, e) to `out` (SparseLines). Lines are split over the pool's threads;
/// each is computed by one thread, so the matrix does not depend on the
/// thread count.
template <class Matrix, class Chunk>
Matrix assemble_lines(Index lines, Index width, Pool& pool, bool parallel, Chunk&& chunk) {
  const int threads = parallel ? pool.threads() : 1;
  std::vector<SparseLines> parts(static_cast<std::size_t>(threads));
  std::vector<Index> bounds(static_cast<std::size_t>(threads) + 1);
  for (int t = 0; t <= threads; ++t) bounds[static_cast<std::size_t>(t)] = lines * t / threads;
  pool.run(lines, parallel, [&](Index s, Index e) {
    const auto t = static_cast<std::size_t>(
        std::lower_bound(bounds.begin(), bounds.end(), s) - bounds.begin());
    chunk(s, e, parts[t]);
  });
  Index nnz = 0;
  for (const SparseLines& part : parts) nnz += static_cast<Index>(part.index.size());
  Matrix M = Matrix::IsRowMajor ? Matrix(lines, width) : Matrix(width, lines);
  M.resizeNonZeros(nnz);
  advise_huge_pages(M);
  int* outer = M.outerIndexPtr();
  Index line = 0, pos = 0;
  outer[0] = 0;
  for (const SparseLines& part : parts) {
    for (int cnt : part.counts) {
      outer[line + 1] = outer[line] + cnt;
      ++line;
    }
    std::copy(part.index.begin(), part.index.end(), M.innerIndexPtr() + pos);
    std::copy(part.value.begin(), part.value.end(), M.valuePtr() + pos);
    pos += static_cast<Index>(part.index.size());
  }
  return M;
}

/// The Galerkin product's columns: make_form() gives each chunk of columns
/// a callable form(J, w) that accumulates w = A p_J (p_J column J of P); the
/// column's lower part is then Pᵀ w restricted to rows ≥ J (rows of P from
/// Pr), and the result is mirrored to the full matrix.
template <class MakeForm>
SpMat galerkin_columns(Index n, const RowSpMat& Pr, Pool& pool, bool parallel, MakeForm&& make_form) {
  const Index nc = Pr.cols();
  const SpMat lower = assemble_lines<SpMat>(nc, nc, pool, parallel, [&](Index s, Index e, SparseLines& out) {
    SparseAccumulator w(n), c(nc);
    auto form = make_form();
    for (Index J = s; J < e; ++J) {
      w.start(J);
      form(J, w);
      c.start(J);
      for (int k : w.touched()) {
        const double wk = w.value(k);
        for (RowSpMat::InnerIterator r(Pr, k); r; ++r)
          if (r.col() >= J) c.add(r.col(), r.value() * wk);
      }
      c.emit(out, false);
    }
  });
  return full_from_lower(lower, {}, pool, parallel);
}

/// Galerkin product Pᵀ A P (A full symmetric, P in both layouts), exactly
/// symmetric: the lower triangle is computed column by column — column J
/// is Pᵀ (A p_J) restricted to rows ≥ J, with sparse accumulators on both
/// levels — and mirrored. Columns are split over the pool's threads, so the
/// result does not depend on the thread count. No n × n_c intermediate
/// (A·P) is formed.
SpMat galerkin(const SpMat& A, const SpMat& P, const RowSpMat& Pr, Pool& pool, bool parallel) {
  return galerkin_columns(A.rows(), Pr, pool, parallel, [&] {
    return [&](Index J, SparseAccumulator& w) {
      for (SpMat::InnerIterator p(P, J); p; ++p)
        for (SpMat::InnerIterator a(A, p.row()); a; ++a) w.add(a.row(), a.value() * p.value());
    };
  });
}

/// Pᵀ A P for the smoothed prolongation P = T − ω D⁻¹ A T of near-null
/// aggregation, with P given only by rows (Pr) and T by columns: column J
/// of P is formed on the fly from t_J, with smooth_prolongation's
/// arithmetic in the same order (equal to Pr's entries bit for bit), so
/// the result equals galerkin(A, P, Pr) without the column-major copy of
/// P (120 MB at 1M fill unknowns, plus the conversion).
SpMat galerkin_smoothed(const SpMat& A, const Eigen::VectorXd& inv_diag, double omega,
                        const SpMat& T, const RowSpMat& Pr, Pool& pool, bool parallel) {
  const Index n = A.rows();
  return galerkin_columns(n, Pr, pool, parallel, [&] {
    return [&, pj = SparseAccumulator(n)](Index J, SparseAccumulator& w) mutable {
      pj.start(J);
      for (SpMat::InnerIterator t(T, J); t; ++t)
        for (SpMat::InnerIterator a(A, t.row()); a; ++a)
          pj.add(a.row(), -omega * inv_diag[a.row()] * a.value() * t.value());
      for (SpMat::InnerIterator t(T, J); t; ++t) pj.add(t.row(), t.value());
      for (int i : pj.sorted_touched()) {
        const double v = pj.value(i);
        if (v == 0.0) continue;  // smooth_prolongation drops exact zeros
        for (SpMat::InnerIterator a(A, i); a; ++a) w.add(a.row(), a.value() * v);
      }
    };
  });
}

Eigen::VectorXd diagonal(const SpMat& A) {
  Eigen::VectorXd d = Eigen::VectorXd::Zero(A.rows());
  for (Index j = 0; j < A.outerSize(); ++j) {
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      if (it.row() == j) d[j] = it.value();
    }
  }
  return d;
}

/// Upper estimate of λ_max(D⁻¹A) for symmetric A with positive diagonal:
/// 1.1 × a 20-step power-iteration Rayleigh quotient, capped by Gershgorin.
double lambda_max_jacobi(const SpMat& A, const Eigen::VectorXd& inv_diag) {
  const Index n = A.rows();
  double gersh = 0.0;
  for (Index j = 0; j < n; ++j) {
    double s = 0.0;
    for (SpMat::InnerIterator it(A, j); it; ++it) s += std::abs(it.value());
    gersh = std::max(gersh, s * inv_diag[j]);  // symmetric: column sums = row sums
  }
  Eigen::VectorXd v(n);
  for (Index i = 0; i < n; ++i) v[i] = 1.0 + 0.5 * std::sin(0.7315 * static_cast<double>(i) + 0.3);
  double rq = 0.0;
  for (int k = 0; k < 20; ++k) {
    Eigen::VectorXd Av = A * v;
    const double vDv = v.dot(v.cwiseQuotient(inv_diag));
    if (!(vDv > 0.0)) break;
    rq = std::max(rq, v.dot(Av) / vDv);
    v = inv_diag.cwiseProduct(Av);
    const double nv = v.norm();
    if (!(nv > 0.0) || !std::isfinite(nv)) break;
    v /= nv;
  }
  if (!(rq > 0.0)) return gersh;
  return std::min(gersh, 1.1 * rq);
}

/// Rows `rows` of P (in that order).
SpMat select_rows(const SpMat& P, const std::vector<int>& rows) {
  const RowSpMat R = P;
  std::vector<Eigen::Triplet<double>> t;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    for (RowSpMat::InnerIterator it(R, rows[k]); it; ++it) {
      t.emplace_back(static_cast<int>(k), static_cast<int>(it.col()), it.value());
    }
  }
  SpMat S(static_cast<Index>(rows.size()), P.cols());
  S.setFromTriplets(t.begin(), t.end());
  return S;
}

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
/// drops the positive weights of obtuse triangles (14 % of camelhead's
/// off-diagonals), which otherwise enter the aggregates and the smoothed
/// prolongation with the wrong sign and make the iteration count grow with
/// the mesh size (docs/multigrid.md). Returns an empty matrix when a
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
/// entries per row). Rows are split over the pool; each row is computed by one thread
/// with the same arithmetic, so P does not depend on the thread count.
RowSpMat smooth_prolongation(const SpMat& A, const Eigen::VectorXd& inv_diag, double omega,
                             const RowSpMat& Tr, Pool& pool, bool parallel) {
  const Index n = A.rows(), nc = Tr.cols();
  return assemble_lines<RowSpMat>(n, nc, pool, parallel, [&](Index s, Index e, SparseLines& out) {
    SparseAccumulator acc(nc);
    for (Index i = s; i < e; ++i) {
      acc.start(i);
      const double w = -omega * inv_diag[i];
      for (SpMat::InnerIterator a(A, i); a; ++a)
        for (RowSpMat::InnerIterator q(Tr, a.row()); q; ++q) acc.add(q.col(), w * a.value() * q.value());
      for (RowSpMat::InnerIterator q(Tr, i); q; ++q) acc.add(q.col(), q.value());
      acc.emit(out, true);
    }
  });
}

/// The tentative prolongation T of one level of smoothed aggregation with a
/// near-null space of several vectors (Vaněk, Mandel, Brezina 1996). The unknowns are grouped into
/// nodes (node_of[i] in [0, n_nodes)); aggregates of nodes come from the
/// strength graph of the node blocks (Frobenius norms; one unknown per node
/// gives the scalar test). Each aggregate's rows of `null` (m × k) are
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
  std::vector<int> nstart(static_cast<std::size_t>(n_nodes) + 1, 0), ndofs(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) ++nstart[static_cast<std::size_t>(node_of[i]) + 1];
  for (int a = 0; a < n_nodes; ++a) nstart[a + 1] += nstart[a];
  {
    std::vector<int> fill(nstart.begin(), nstart.end() - 1);
    for (Index i = 0; i < n; ++i) ndofs[static_cast<std::size_t>(fill[node_of[i]]++)] = static_cast<int>(i);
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
  std::vector<int> astart(static_cast<std::size_t>(count) + 1, 0), adofs(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) ++astart[static_cast<std::size_t>(agg[node_of[i]]) + 1];
  for (int a = 0; a < count; ++a) astart[a + 1] += astart[a];
  {
    std::vector<int> fill(astart.begin(), astart.end() - 1);
    for (Index i = 0; i < n; ++i) adofs[static_cast<std::size_t>(fill[agg[node_of[i]]]++)] = static_cast<int>(i);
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
    for (int r = 0; r < m; ++r) Bm.row(r) = null.row(adofs[static_cast<std::size_t>(astart[a] + r)]);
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
        if (Qm(r, q) != 0.0) t.emplace_back(adofs[static_cast<std::size_t>(astart[a] + r)], col, Qm(r, q));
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

/// One coarsening step of smoothed aggregation. Scalar aggregation: the
/// prolongation P (T, Tr and Pr empty). Near-null space (block): the
/// tentative T (both layouts), ω and the rows Pr of P = T − ω D⁻¹ A T
/// (P itself empty; Pr empty too when ω = 0, P = T). prolongation() has no
/// columns or as many as A when the coarsening stalled.
struct Coarsening {
  SpMat P, T;
  RowSpMat Tr, Pr;
  double omega = 0.0;
  Index columns() const { return T.rows() > 0 ? T.cols() : P.cols(); }
  /// P column-major, moved out (converted from Pr for the block case).
  SpMat take_prolongation() {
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
};

Coarsening coarsen(const SpMat& A, const Eigen::VectorXd& inv_diag, double lmax,
                   const AggregationOptions& o, bool block, std::vector<int>& node_of, int& n_nodes,
                   Eigen::MatrixXd& null, Pool& pool, bool parallel) {
  Coarsening c;
  if (!block) {
    take(c.P, aggregate(A, inv_diag, lmax, o));
    return c;
  }
  take(c.T, tentative_block(A, inv_diag, o, node_of, n_nodes, null));
  c.T.makeCompressed();
  c.Tr = c.T;
  c.omega = o.prolongation_damping / lmax;
  if (o.prolongation_damping != 0.0) take(c.Pr, smooth_prolongation(A, inv_diag, c.omega, c.Tr, pool, parallel));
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

}  // namespace

// ---- hierarchy -------------------------------------------------------------------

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
    SpMat R = select_rows(P, rows);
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

MultigridHierarchy aggregation_hierarchy(const SpMat& A, const AggregationOptions& options) {
  return aggregation_hierarchy(A, Eigen::MatrixXd(), options);
}

MultigridHierarchy aggregation_hierarchy(const SpMat& A, const Eigen::MatrixXd& near_null,
                                         const AggregationOptions& options) {
  check_aggregation(options);
  check_near_null(near_null);
  if (A.rows() != A.cols()) throw SolverError("aggregation_hierarchy: matrix is not square");
  const bool block = near_null.size() > 0;
  if (block && near_null.rows() != A.rows()) {
    throw SolverError("aggregation_hierarchy: near-null space has " + std::to_string(near_null.rows()) +
                      " rows for " + std::to_string(A.rows()) + " unknowns");
  }
  SpMat lower = A.triangularView<Eigen::Lower>();
  lower.makeCompressed();
  Pool serial(1);
  SpMat Al = full_from_lower(lower, {}, serial, false);
  Eigen::MatrixXd null = near_null;
  std::vector<int> node_of(static_cast<std::size_t>(A.rows()));
  for (Index i = 0; i < A.rows(); ++i) node_of[static_cast<std::size_t>(i)] = static_cast<int>(i);
  int n_nodes = static_cast<int>(A.rows());
  MultigridHierarchy h;
  while (Al.rows() > options.coarse_size && h.levels() < options.max_levels) {
    const Eigen::VectorXd d = diagonal(Al);
    if (!(d.minCoeff() > 0.0)) throw SolverError("aggregation_hierarchy: non-positive diagonal");
    const Eigen::VectorXd inv_diag = d.cwiseInverse();
    SpMat P = coarsen(Al, inv_diag, lambda_max_jacobi(Al, inv_diag), options, block, node_of,
                      n_nodes, null, serial, false)
                  .take_prolongation();
    if (P.cols() == 0 || P.cols() >= Al.rows()) break;  // coarsening stalled
    take(Al, galerkin(Al, P, RowSpMat(P), serial, false));
    h.prolongations.emplace_back().swap(P);
  }
  return h;
}

// ---- solver ----------------------------------------------------------------------

struct MultigridSolver::Impl {
  /// A block of right-hand sides / iterates: n × k, row-major, so that one
  /// pass over a sparse row serves all k columns.
  using Block = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  /// Columns solved together (blocks of B are cut to this width).
  static constexpr int kMaxBlock = 4;

  struct Level {
    SpMat A;  ///< full symmetric: column j is row j
    Eigen::VectorXd inv_diag;
    double lmax = 1.0;
    SpMat P;     ///< to the next coarser level; columns = rows of Pᵀ
    RowSpMat Pr; ///< the same, row-major (rows of P)
    /// Implicit prolongation P = T − ω D⁻¹ A T (near-null aggregation): only
    /// the tentative T is kept (both layouts); P and Pr are then empty.
    bool implicit = false;
    double omega = 0.0;
    SpMat T;
    RowSpMat Tr;
    Block x, b, r, d, xn;
    /// K-cycle work blocks (saved right-hand side, the two Krylov
    /// directions' images under A, the first direction); empty otherwise.
    Block kb, kc, kv, kw;
    bool parallel = false;
  };

  explicit Impl(int threads) : pool(threads) {}

  Pool pool;
  std::vector<Level> levels;
  /// Breadth-first renumbering of the finest level (new = order(old));
  /// empty when MultigridOptions::reorder is off.
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> order;
  Eigen::SimplicialLLT<SpMat, Eigen::Lower> coarse;
  Index coarse_nnz = 0;
  /// Components factored directly (MultigridOptions::direct_component_size):
  /// the last n_direct unknowns of the renumbering, their lower triangle
  /// (for the residuals) and their CHOLMOD factor (kept across factor() calls,
  /// so a repeated pattern reuses its analysis).
  Index n_direct = 0;
  SpMat direct_A;
  std::unique_ptr<LinearSolver> direct;
  /// Unknowns of the multigrid part (the finest level; 0 without one).
  Index mg_rows() const { return levels.empty() ? 0 : levels.front().A.rows(); }

  /// A caller's column v in the solver's numbering, cut into the multigrid
  /// part (mg, mg_rows()) and the direct part (direct, n_direct); a null
  /// part is skipped.
  template <class Column>
  void gather(const Column& v, Eigen::VectorXd* mg, Eigen::VectorXd* direct) const {
    const Index n_mg = mg_rows();
    if (mg) mg->resize(n_mg);
    if (direct) direct->resize(n_direct);
    if (order.size() == 0) {  // no renumbering, so no direct part
      if (mg) *mg = v;
      return;
    }
    const int* nw = order.indices().data();
    for (Index i = 0; i < v.size(); ++i) {
      const Index j = nw[i];
      if (j < n_mg) {
        if (mg) (*mg)[j] = v[i];
      } else if (direct) {
        (*direct)[j - n_mg] = v[i];
      }
    }
  }
  /// The inverse of gather: the caller's column v from the multigrid part
  /// (mg[j · mg_stride], a column of a row-major block or a vector) and the
  /// direct part; the rows of a null part are left as they are.
  template <class Column>
  void scatter(const double* mg, Index mg_stride, const double* direct, Column&& v) const {
    const Index n_mg = mg_rows();
    if (order.size() == 0) {
      if (mg)
        for (Index i = 0; i < v.size(); ++i) v[i] = mg[i * mg_stride];
      return;
    }
    const int* nw = order.indices().data();
    for (Index i = 0; i < v.size(); ++i) {
      const Index j = nw[i];
      if (j < n_mg) {
        if (mg) v[i] = mg[j * mg_stride];
      } else if (direct) {
        v[i] = direct[j - n_mg];
      }
    }
  }
  double chebyshev_ratio = 30.0;
  int smoothing_steps = 2;
  MultigridCycle cycle_kind = MultigridCycle::V;

  /// An n × k zero block whose pages are advised huge before they are
  /// first written (advise_huge_pages; large blocks only).
  static Block zero_block(Index n, Index k) {
    Block B(n, k);
    advise_huge_pages(B.data(), static_cast<std::size_t>(B.size()) * sizeof(double));
    B.setZero();
    return B;
  }

  /// Sizes every level's work blocks for k columns (and the K-cycle's on
  /// the levels between the finest and the coarsest; empty elsewhere).
  void set_width(int k) {
    for (std::size_t l = 0; l < levels.size(); ++l) {
      Level& L = levels[l];
      const Index n = L.A.rows();
      const bool krylov = cycle_kind == MultigridCycle::K && l > 0 && l + 1 < levels.size();
      auto size = [&](Block& B) {
        if (B.rows() != n || B.cols() != k) B = zero_block(n, k);
      };
      for (Block* B : {&L.x, &L.b, &L.r, &L.d, &L.xn}) size(*B);
      for (Block* B : {&L.kb, &L.kc, &L.kv, &L.kw}) {
        if (krylov) size(*B);
        else *B = Block();
      }
    }
  }

  /// Y = S X for a sparse matrix S stored by rows (CSR arrays `outer`,
  /// `inner`, `val`), k columns, rows [s, e); Y += S X when accumulate,
  /// Y = B − S X when bp (B) is given.
  template <int K>
  static void spmm_rows(Index s, Index e, const int* outer, const int* inner, const double* val,
                        const double* xp, double* yp, const double* bp, bool accumulate, int k) {
    const int kk = K > 0 ? K : k;
    for (Index i = s; i < e; ++i) {
      double acc[kMaxBlock] = {0.0, 0.0, 0.0, 0.0};
      for (int p = outer[i]; p < outer[i + 1]; ++p) {
        const double v = val[p];
        const double* xr = xp + static_cast<Index>(inner[p]) * kk;
        for (int c = 0; c < kk; ++c) acc[c] += v * xr[c];
      }
      double* yr = yp + i * kk;
      if (bp) {
        const double* br = bp + i * kk;
        for (int c = 0; c < kk; ++c) yr[c] = br[c] - acc[c];
      } else if (accumulate) {
        for (int c = 0; c < kk; ++c) yr[c] += acc[c];
      } else {
        for (int c = 0; c < kk; ++c) yr[c] = acc[c];
      }
    }
  }

  static void spmm(Index s, Index e, const int* outer, const int* inner, const double* val,
                   const double* xp, double* yp, const double* bp, bool accumulate, int k) {
    switch (k) {  // fixed widths unroll the column loop
      case 1: spmm_rows<1>(s, e, outer, inner, val, xp, yp, bp, accumulate, k); break;
      case 3: spmm_rows<3>(s, e, outer, inner, val, xp, yp, bp, accumulate, k); break;
      default: spmm_rows<0>(s, e, outer, inner, val, xp, yp, bp, accumulate, k); break;
    }
  }

  /// R = B − A X on level L (A symmetric: its CSC arrays are its rows).
  void residual(Level& L, const Block& X, const Block& B, Block& R) {
    const int k = static_cast<int>(X.cols());
    pool.run(L.A.rows(), L.parallel, [&](Index s, Index e) {
      spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), X.data(), R.data(),
           B.data(), false, k);
    });
  }

  /// r −= A x on the finest level for one column, x[i] = xp[i · stride]
  /// (a column of a row-major block, or a vector for stride 1); O(n) memory.
  void subtract_finest_product(const double* xp, Index stride, Eigen::VectorXd& r) {
    const Level& F = levels.front();
    const int* outer = F.A.outerIndexPtr();
    const int* inner = F.A.innerIndexPtr();
    const double* val = F.A.valuePtr();
    pool.run(F.A.rows(), F.parallel, [&](Index s, Index e) {  // A symmetric: CSC columns are rows
      for (Index i = s; i < e; ++i) {
        double acc = 0.0;
        for (int p = outer[i]; p < outer[i + 1]; ++p) acc += val[p] * xp[inner[p] * stride];
        r[i] -= acc;
      }
    });
  }

  /// Y = A X.
  void apply(Level& L, const Block& X, Block& Y) {
    const int k = static_cast<int>(X.cols());
    pool.run(L.A.rows(), L.parallel, [&](Index s, Index e) {
      spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), X.data(), Y.data(),
           nullptr, false, k);
    });
  }

  /// Chebyshev smoothing of A X = B on level L (X in L.x; zero_initial: X = 0).
  void smooth(Level& L, bool zero_initial) {
    const double lmax = L.lmax;
    const double lmin = lmax / chebyshev_ratio;
    const double theta = 0.5 * (lmax + lmin);
    const double delta = 0.5 * (lmax - lmin);
    const double sigma = theta / delta;
    double rho = 1.0 / sigma;
    const int k = static_cast<int>(L.x.cols());
    const double* dinv = L.inv_diag.data();
    for (int step = 0; step < smoothing_steps; ++step) {
      double c1 = 0.0, c2 = 1.0 / theta;
      if (step > 0) {
        const double rho_new = 1.0 / (2.0 * sigma - rho);
        c1 = rho_new * rho;
        c2 = 2.0 * rho_new / delta;
        rho = rho_new;
      }
      const double* bp = L.b.data();
      const double* xp = L.x.data();
      double* dp = L.d.data();
      double* xn = L.xn.data();
      double* rp = L.r.data();
      if (step == 0 && zero_initial) {
        pool.run(L.A.rows(), L.parallel, [&](Index s, Index e) {
          for (Index i = s; i < e; ++i)
            for (int c = 0; c < k; ++c) {
              const Index q = i * k + c;
              dp[q] = c2 * dinv[i] * bp[q];
              xn[q] = dp[q];
            }
        });
      } else {
        pool.run(L.A.rows(), L.parallel, [&](Index s, Index e) {
          // r = b − A x for this chunk's rows, then the Chebyshev update.
          spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), xp, rp, bp, false,
               k);
          for (Index i = s; i < e; ++i)
            for (int c = 0; c < k; ++c) {
              const Index q = i * k + c;
              dp[q] = c1 * dp[q] + c2 * dinv[i] * rp[q];
              xn[q] = xp[q] + dp[q];
            }
        });
      }
      L.x.swap(L.xn);
    }
  }

  /// One cycle on level l for A X = B (L.b), improving L.x.
  void cycle(std::size_t l, bool zero_initial) {
    Level& L = levels[l];
    const int k = static_cast<int>(L.x.cols());
    if (l + 1 == levels.size()) {
      const Eigen::MatrixXd rhs = L.b;  // the coarse factor solves column-major blocks
      L.x = coarse.solve(rhs);
      return;
    }
    smooth(L, zero_initial);
    residual(L, L.x, L.b, L.r);
    Level& C = levels[l + 1];
    if (L.implicit) {
      // C.b = Pᵀ R = Tᵀ (R − A (ω D⁻¹ R)).
      const double* rp = L.r.data();
      double* dp = L.d.data();
      const double w = L.omega;
      pool.run(L.A.rows(), L.parallel, [&](Index s, Index e) {
        for (Index i = s; i < e; ++i)
          for (int c = 0; c < k; ++c) dp[i * k + c] = w * L.inv_diag[i] * rp[i * k + c];
      });
      pool.run(L.A.rows(), L.parallel, [&](Index s, Index e) {
        spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), L.d.data(),
             L.xn.data(), L.r.data(), false, k);
      });
      pool.run(L.T.cols(), L.parallel, [&](Index s, Index e) {
        spmm(s, e, L.T.outerIndexPtr(), L.T.innerIndexPtr(), L.T.valuePtr(), L.xn.data(),
             C.b.data(), nullptr, false, k);
      });
    } else {
      // C.b = Pᵀ R (P's CSC columns are the rows of Pᵀ).
      pool.run(L.P.cols(), L.parallel, [&](Index s, Index e) {
        spmm(s, e, L.P.outerIndexPtr(), L.P.innerIndexPtr(), L.P.valuePtr(), L.r.data(),
             C.b.data(), nullptr, false, k);
      });
    }
    coarse_correction(l + 1);
    if (L.implicit) {
      // X += P X_c = E − ω D⁻¹ A E with E = T X_c.
      pool.run(L.Tr.rows(), L.parallel, [&](Index s, Index e) {
        spmm(s, e, L.Tr.outerIndexPtr(), L.Tr.innerIndexPtr(), L.Tr.valuePtr(), C.x.data(),
             L.d.data(), nullptr, false, k);
      });
      const double* ep = L.d.data();
      double* ap = L.xn.data();
      double* xp = L.x.data();
      const double w = L.omega;
      pool.run(L.A.rows(), L.parallel, [&](Index s, Index e) {
        spmm(s, e, L.A.outerIndexPtr(), L.A.innerIndexPtr(), L.A.valuePtr(), ep, ap, nullptr,
             false, k);
        for (Index i = s; i < e; ++i)
          for (int c = 0; c < k; ++c) {
            const Index q = i * k + c;
            xp[q] += ep[q] - w * L.inv_diag[i] * ap[q];
          }
      });
    } else {
      // X += P X_c.
      pool.run(L.Pr.rows(), L.parallel, [&](Index s, Index e) {
        spmm(s, e, L.Pr.outerIndexPtr(), L.Pr.innerIndexPtr(), L.Pr.valuePtr(), C.x.data(),
             L.x.data(), nullptr, true, k);
      });
    }
    smooth(L, false);
  }

  /// Approximate solve of A_c X = B on level c (B in C.b, X into C.x):
  /// one cycle (V), two (W), or for the K-cycle two steps of a Krylov
  /// method preconditioned by the cycle (Notay & Vassilevski 2008): with
  /// c₁ = cycle(b), v = A c₁, ρ₁ = c₁ᵀv, α₁ = c₁ᵀb and r̃ = b − (α₁/ρ₁) v, stop
  /// at X = (α₁/ρ₁) c₁ when every column has ‖r̃‖ ≤ 0.25 ‖b‖; else with
  /// d = cycle(r̃), w = A d, γ = dᵀv, β = dᵀw, α₂ = dᵀr̃, ρ₂ = β − γ²/ρ₁:
  /// X = (α₁/ρ₁ − γα₂/(ρ₁ρ₂)) c₁ + (α₂/ρ₂) d, the A-norm minimiser over
  /// span{c₁, d}. The coarsest level is solved exactly (one visit).
  void coarse_correction(std::size_t c) {
    Level& C = levels[c];
    const bool inner = c + 1 < levels.size();
    if (cycle_kind != MultigridCycle::K || !inner) {
      C.x.setZero();
      cycle(c, true);
      if (cycle_kind == MultigridCycle::W && inner) cycle(c, false);
      return;
    }
    const int k = static_cast<int>(C.x.cols());
    const Index n = C.A.rows();
    C.kb = C.b;
    C.x.setZero();
    cycle(c, true);
    C.kc = C.x;
    apply(C, C.kc, C.kv);
    double rho1[kMaxBlock], alpha1[kMaxBlock], bb[kMaxBlock], tt[kMaxBlock], a1[kMaxBlock];
    column_dots(C.kc, C.kv, rho1);
    column_dots(C.kc, C.kb, alpha1);
    column_dots(C.kb, C.kb, bb);
    for (int j = 0; j < k; ++j) a1[j] = rho1[j] > 0.0 ? alpha1[j] / rho1[j] : 0.0;
    for (Index i = 0; i < n; ++i)
      for (int j = 0; j < k; ++j) C.b(i, j) = C.kb(i, j) - a1[j] * C.kv(i, j);
    column_dots(C.b, C.b, tt);
    bool again = false;
    for (int j = 0; j < k; ++j)
      if (rho1[j] > 0.0 && tt[j] > 0.0625 * bb[j]) again = true;
    if (!again) {
      for (Index i = 0; i < n; ++i)
        for (int j = 0; j < k; ++j) C.x(i, j) = a1[j] * C.kc(i, j);
      return;
    }
    C.x.setZero();
    cycle(c, true);  // d, from r̃ in C.b
    apply(C, C.x, C.kw);
    double gamma[kMaxBlock], beta[kMaxBlock], alpha2[kMaxBlock], cc[kMaxBlock], cd[kMaxBlock];
    column_dots(C.x, C.kv, gamma);
    column_dots(C.x, C.kw, beta);
    column_dots(C.x, C.b, alpha2);
    for (int j = 0; j < k; ++j) {
      cc[j] = a1[j];
      cd[j] = 0.0;
      if (!(rho1[j] > 0.0)) continue;
      const double rho2 = beta[j] - gamma[j] * gamma[j] / rho1[j];
      if (rho2 > 1e-14 * beta[j] && std::isfinite(rho2)) {
        cc[j] = a1[j] - gamma[j] * alpha2[j] / (rho1[j] * rho2);
        cd[j] = alpha2[j] / rho2;
      }
    }
    for (Index i = 0; i < n; ++i)
      for (int j = 0; j < k; ++j) C.x(i, j) = cc[j] * C.kc(i, j) + cd[j] * C.x(i, j);
  }

  /// Per-column dot products of two n × k blocks, summed serially in row
  /// order (deterministic).
  static void column_dots(const Block& A, const Block& B, double* out) {
    const Index k = A.cols();
    for (Index c = 0; c < k; ++c) out[c] = 0.0;
    const double* a = A.data();
    const double* b = B.data();
    for (Index i = 0; i < A.rows(); ++i)
      for (Index c = 0; c < k; ++c) out[c] += a[i * k + c] * b[i * k + c];
  }

};

MultigridSolver::MultigridSolver(const LinearSolverOptions& options, const MultigridOptions& mg)
    : SpdSolverBase(options), mg_(mg) {
  if (mg.smoothing_steps < 1) throw SolverError("MultigridOptions: smoothing_steps must be >= 1");
  if (!std::isfinite(mg.chebyshev_ratio) || mg.chebyshev_ratio <= 1.0) {
    throw SolverError("MultigridOptions: chebyshev_ratio must be finite and > 1");
  }
  if (mg.threads < 1) throw SolverError("MultigridOptions: threads must be >= 1");
  if (mg.parallel_min_rows < 0) throw SolverError("MultigridOptions: parallel_min_rows must be >= 0");
  if (mg.direct_component_size < 0) {
    throw SolverError("MultigridOptions: direct_component_size must be >= 0");
  }
  if (mg.default_max_iterations < 1) {
    throw SolverError("MultigridOptions: default_max_iterations must be >= 1");
  }
  check_aggregation(mg.aggregation);
  impl_ = std::make_unique<Impl>(mg.threads);
}

MultigridSolver::MultigridSolver(const LinearSolverOptions& options, const MultigridOptions& mg,
                                 MultigridHierarchy hierarchy)
    : MultigridSolver(options, mg) {
  hierarchy.validate();
  geometric_ = std::move(hierarchy);
}

MultigridSolver::~MultigridSolver() = default;

void MultigridSolver::set_near_null_space(Eigen::MatrixXd near_null) {
  check_near_null(near_null);
  near_null_ = std::move(near_null);
}

MultigridOptions fourth_order_multigrid_options(bool pcg) {
  MultigridOptions o;
  o.pcg = pcg;
  o.cycle = MultigridCycle::K;
  o.aggregation.strength = 0.05;
  return o;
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
    new_of_old = breadth_first_order(lower, split ? &sizes : nullptr);
    if (split) im.n_direct = move_small_components_last(new_of_old, sizes, mg_.direct_component_size);
    im.order.resize(n);
    for (Index i = 0; i < n; ++i) im.order.indices()[i] = new_of_old[static_cast<std::size_t>(i)];
  }
  const bool parallel = n >= mg_.parallel_min_rows;
  if (im.n_direct == 0) {
    im.direct.reset();
    return full_from_lower(lower, new_of_old, im.pool, parallel);
  }
  // The small components: the trailing unknowns, a diagonal block of their
  // own (no entry couples components), factored by CHOLMOD.
  const Index n_mg = n - im.n_direct;
  {
    SpMat Ad = full_from_lower(lower, new_of_old, im.pool, parallel, n_mg, im.n_direct);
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
  return full_from_lower(lower, new_of_old, im.pool, parallel, 0, n_mg);
}

void MultigridSolver::factor_lower(const SpMat& lower) {
  const auto t0 = std::chrono::steady_clock::now();
  SpMat A = full_matrix(lower);
  factor_full(A);
  setup_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void MultigridSolver::factor_lower_owned(SpMat&& lower) {
  const auto t0 = std::chrono::steady_clock::now();
  SpMat A = full_matrix(lower);
  SpMat().swap(lower);  // the hierarchy's finest level is the only copy from here on
  factor_full(A);
  setup_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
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
    null = im.order.size() > 0 ? Eigen::MatrixXd((im.order * near_null_).topRows(A.rows())) : near_null_;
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
    const Eigen::VectorXd d = diagonal(L.A);
    if (!(d.minCoeff() > 0.0)) {
      im.levels.clear();
      fail("level " + std::to_string(l) +
           " has a non-positive diagonal entry (a coarse unknown without fine support?)");
    }
    L.inv_diag = d.cwiseInverse();
    L.lmax = lambda_max_jacobi(L.A, L.inv_diag);
    L.parallel = n >= mg_.parallel_min_rows;
    bool coarsest = true;
    if (geometric_) {
      if (l < geometric_->prolongations.size()) {
        L.P = geometric_->prolongations[l];
        coarsest = false;
      }
    } else if (n > ag.coarse_size && static_cast<int>(l) + 1 < ag.max_levels) {
      Coarsening c = coarsen(L.A, L.inv_diag, L.lmax, ag, block, node_of, n_nodes, null, im.pool,
                             L.parallel);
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
          SpMat Ac = c.Pr.rows() > 0
                         ? galerkin_smoothed(L.A, L.inv_diag, L.omega, L.T, c.Pr, im.pool, L.parallel)
                         : galerkin(L.A, L.T, L.Tr, im.pool, L.parallel);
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
      SpMat Ac = galerkin(L.A, L.P, L.Pr, im.pool, L.parallel);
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

Eigen::MatrixXd MultigridSolver::own_residual(const Eigen::MatrixXd& B,
                                              const Eigen::MatrixXd& X) const {
  Impl& im = *impl_;
  const Index n_mg = im.mg_rows();
  Eigen::MatrixXd R(B.rows(), B.cols());
  Eigen::VectorXd x(n_mg), r(n_mg), xd(im.n_direct), rd(im.n_direct);
  for (Index c = 0; c < B.cols(); ++c) {  // one column at a time: O(n) extra memory
    // In the solver's numbering: r = P b − A (P x), returned as Pᵀ r.
    im.gather(B.col(c), &r, &rd);
    im.gather(X.col(c), &x, &xd);
    if (n_mg > 0) im.subtract_finest_product(x.data(), 1, r);
    if (im.n_direct > 0) rd.noalias() -= im.direct_A.selfadjointView<Eigen::Lower>() * xd;
    im.scatter(r.data(), 1, rd.data(), R.col(c));
  }
  return R;
}

Eigen::MatrixXd MultigridSolver::solve_factored(const Eigen::MatrixXd& B) {
  Impl& im = *impl_;
  using Block = Impl::Block;
  const LinearSolverOptions& o = options();
  const int max_it = o.max_iterations > 0 ? o.max_iterations : mg_.default_max_iterations;
  const double tol = o.tolerance;
  const Index n = im.mg_rows();
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(B.rows(), B.cols());
  history_.assign(static_cast<std::size_t>(B.cols()), {});
  report_.converged = true;
  report_.iterations = 0;
  if (im.n_direct > 0) {
    // The directly factored components: one CHOLMOD solve of their rows
    // (the trailing unknowns of the solver's numbering).
    Eigen::MatrixXd Bd(im.n_direct, B.cols());
    Eigen::VectorXd d;
    for (Index c = 0; c < B.cols(); ++c) {
      im.gather(B.col(c), nullptr, &d);
      Bd.col(c) = d;
    }
    const Eigen::MatrixXd Xd = im.direct->solve(Bd);
    for (Index c = 0; c < B.cols(); ++c) im.scatter(nullptr, 0, Xd.col(c).data(), X.col(c));
    report_.converged = im.direct->last_report().converged;
    report_.iterations = 1;
  }
  if (n == 0) return X;
  Impl::Level& F = im.levels.front();
  // The multigrid part, solved in the breadth-first numbering (its first n
  // unknowns), returned in the caller's.
  auto column_of_B = [&](Index c) {
    Eigen::VectorXd v;
    im.gather(B.col(c), &v, nullptr);
    return v;
  };
  // Columns with a zero right-hand side are exact at x = 0; the others are
  // solved in blocks of up to kMaxBlock columns, each column with its own
  // iteration (scalars, stopping) but sharing every pass over the matrices.
  std::vector<Index> todo;
  for (Index c = 0; c < B.cols(); ++c)
    if (column_of_B(c).norm() != 0.0) todo.push_back(c);
  for (std::size_t first = 0; first < todo.size(); first += Impl::kMaxBlock) {
    const int k = static_cast<int>(std::min<std::size_t>(Impl::kMaxBlock, todo.size() - first));
    im.set_width(k);
    Block b = Impl::zero_block(n, k);
    for (int c = 0; c < k; ++c) b.col(c) = column_of_B(todo[first + c]);
    double bn[Impl::kMaxBlock], rr[Impl::kMaxBlock];
    Impl::column_dots(b, b, bn);
    for (int c = 0; c < k; ++c) bn[c] = std::sqrt(bn[c]);
    bool active[Impl::kMaxBlock], ok[Impl::kMaxBlock];
    int its[Impl::kMaxBlock];
    for (int c = 0; c < k; ++c) {
      active[c] = true;
      ok[c] = false;
      its[c] = 0;
    }
    auto hist = [&](int c) -> std::vector<double>& {
      return history_[static_cast<std::size_t>(todo[first + c])];
    };
    auto store = [&](int c, const Block& x) {
      im.scatter(x.data() + c, k, nullptr, X.col(todo[first + c]));
    };
    auto any_active = [&] {
      for (int c = 0; c < k; ++c)
        if (active[c]) return true;
      return false;
    };
    if (!mg_.pcg) {
      Block r(n, k);
      F.b = b;
      F.x.setZero();
      for (int it = 0; it < max_it && any_active(); ++it) {
        im.cycle(0, it == 0);
        im.residual(F, F.x, F.b, r);
        Impl::column_dots(r, r, rr);
        for (int c = 0; c < k; ++c) {
          if (!active[c]) continue;
          const double rel = std::sqrt(rr[c]) / bn[c];
          its[c] = it + 1;
          hist(c).push_back(rel);
          if (!std::isfinite(rel) || rel > 1e6) {  // diverging: report
            active[c] = false;
            store(c, F.x);
          } else if (rel <= tol) {
            active[c] = false;
            ok[c] = true;
            store(c, F.x);
          }
        }
      }
      for (int c = 0; c < k; ++c)
        if (active[c]) store(c, F.x);
    } else {
      // The K-cycle is not a fixed linear operator: flexible CG (Notay
      // 2000), β = zᵀ(r − r_prev) / z_prevᵀ r_prev, keeps the iteration a
      // conjugate-direction method with it; for a linear cycle it equals CG.
      // With r = r_prev − α q the numerator is −α zᵀq, so r_prev is not kept.
      // Memory: the residual r lives in the finest level's right-hand side
      // F.b and the preconditioned z in its iterate F.x (the cycle reads and
      // writes them there anyway); besides them only x, p and q are n × k.
      const bool flexible = mg_.cycle == MultigridCycle::K;
      F.b.swap(b);  // r = b lives in F.b; the true residual reads B itself
      Block().swap(b);
      Block x = Impl::zero_block(n, k), p = Impl::zero_block(n, k), q = Impl::zero_block(n, k);
      auto precondition = [&] {  // F.x = C F.b
        F.x.setZero();
        im.cycle(0, true);
      };
      precondition();
      p = F.x;
      double rz[Impl::kMaxBlock], pq[Impl::kMaxBlock], alpha[Impl::kMaxBlock];
      Impl::column_dots(F.b, F.x, rz);
      Eigen::VectorXd rt;
      for (int it = 0; it < max_it && any_active(); ++it) {
        im.apply(F, p, q);
        Impl::column_dots(p, q, pq);
        for (int c = 0; c < k; ++c) {
          alpha[c] = 0.0;
          if (!active[c]) continue;
          if (!(pq[c] > 0.0) || !std::isfinite(rz[c])) {  // not SPD (or preconditioner not)
            active[c] = false;
            continue;
          }
          alpha[c] = rz[c] / pq[c];
        }
        double* rp = F.b.data();
        for (Index i = 0; i < n; ++i)
          for (int c = 0; c < k; ++c) {
            x(i, c) += alpha[c] * p(i, c);
            rp[i * k + c] -= alpha[c] * q(i, c);
          }
        Impl::column_dots(F.b, F.b, rr);
        for (int c = 0; c < k; ++c) {
          if (!(active[c] && std::sqrt(rr[c]) / bn[c] <= tol)) continue;
          // Confirm with the true residual b − A x, one column at a time.
          rt = column_of_B(todo[first + c]);
          im.subtract_finest_product(x.data() + c, k, rt);
          rr[c] = rt.squaredNorm();
          for (Index i = 0; i < n; ++i) rp[i * k + c] = rt[i];
        }
        for (int c = 0; c < k; ++c) {
          if (!active[c]) continue;
          const double rel = std::sqrt(rr[c]) / bn[c];
          its[c] = it + 1;
          hist(c).push_back(rel);
          if (!std::isfinite(rel)) {
            active[c] = false;
          } else if (rel <= tol) {
            active[c] = false;
            ok[c] = true;
          }
        }
        if (!any_active()) break;
        precondition();
        double rz_new[Impl::kMaxBlock], beta[Impl::kMaxBlock], qz[Impl::kMaxBlock];
        Impl::column_dots(F.b, F.x, rz_new);
        if (flexible) Impl::column_dots(q, F.x, qz);
        for (int c = 0; c < k; ++c) {
          const double num = flexible ? -alpha[c] * qz[c] : rz_new[c];
          beta[c] = active[c] ? num / rz[c] : 0.0;
          if (active[c]) rz[c] = rz_new[c];
        }
        const double* zp = F.x.data();
        for (Index i = 0; i < n; ++i)
          for (int c = 0; c < k; ++c)
            if (active[c]) p(i, c) = zp[i * k + c] + beta[c] * p(i, c);
      }
      for (int c = 0; c < k; ++c) store(c, x);
    }
    for (int c = 0; c < k; ++c) {
      report_.converged = report_.converged && ok[c];
      report_.iterations = std::max(report_.iterations, its[c]);
    }
  }
  return X;
}

}  // namespace blend::solvers
