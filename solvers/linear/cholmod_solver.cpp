#include "solvers/linear/cholmod_solver.h"

#include <cholmod.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "solvers/common/parallel.h"

namespace blend::solvers {

namespace {

std::string status_text(int status) {
  switch (status) {
    case CHOLMOD_OK: return "CHOLMOD_OK";
    case CHOLMOD_NOT_INSTALLED: return "CHOLMOD_NOT_INSTALLED";
    case CHOLMOD_OUT_OF_MEMORY: return "CHOLMOD_OUT_OF_MEMORY";
    case CHOLMOD_TOO_LARGE: return "CHOLMOD_TOO_LARGE";
    case CHOLMOD_INVALID: return "CHOLMOD_INVALID";
    case CHOLMOD_GPU_PROBLEM: return "CHOLMOD_GPU_PROBLEM";
    case CHOLMOD_NOT_POSDEF: return "CHOLMOD_NOT_POSDEF";
    case CHOLMOD_DSMALL: return "CHOLMOD_DSMALL";
    default: return "unknown";
  }
}

std::string status_note(int status) {
  return "CHOLMOD status " + std::to_string(status) + ", " + status_text(status);
}

// Transparent huge pages for CHOLMOD's large blocks. A factor of a few
// hundred thousand unknowns takes about a hundred MB. With 4 KiB pages,
// first touching it costs one page fault per page (slow on virtual
// machines) and the back-substitution is TLB-bound. Advising the kernel to
// back large blocks with 2 MiB pages (where transparent huge pages are in
// `madvise` mode, Debian's default) makes the first factorization and every
// solve markedly faster (docs/performance.md). The hooks only add advice to
// the C allocator's blocks, so memory is still released with free().

constexpr std::size_t kHugeAdviceBytes = std::size_t{8} << 20;  // 8 MiB
constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;

void advise_huge(void* p, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  if (p == nullptr || bytes < kHugeAdviceBytes) return;
  const auto begin = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t lo = (begin + kHugePage - 1) & ~(kHugePage - 1);
  const std::uintptr_t hi = (begin + bytes) & ~(kHugePage - 1);
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);  // advice only
#else
  (void)p;
  (void)bytes;
#endif
}

void* huge_malloc(std::size_t bytes) {
  void* p = std::malloc(bytes);
  advise_huge(p, bytes);
  return p;
}
void* huge_calloc(std::size_t count, std::size_t size) {
  void* p = std::calloc(count, size);
  if (size != 0 && count <= SIZE_MAX / size) advise_huge(p, count * size);
  return p;
}
void* huge_realloc(void* old, std::size_t bytes) {
  void* p = std::realloc(old, bytes);
  advise_huge(p, bytes);
  return p;
}

void install_allocator_hooks() {
  static std::once_flag once;
  std::call_once(once, [] {
    SuiteSparse_config.malloc_func = huge_malloc;
    SuiteSparse_config.calloc_func = huge_calloc;
    SuiteSparse_config.realloc_func = huge_realloc;
    SuiteSparse_config.free_func = std::free;
  });
}

/// Non-owning CHOLMOD view of a lower-triangle Eigen matrix (stype = -1).
cholmod_sparse view_lower(const SpMat& L) {
  cholmod_sparse A{};
  A.nrow = static_cast<size_t>(L.rows());
  A.ncol = static_cast<size_t>(L.cols());
  A.nzmax = static_cast<size_t>(L.nonZeros());
  A.p = const_cast<int*>(L.outerIndexPtr());
  A.i = const_cast<int*>(L.innerIndexPtr());
  A.nz = nullptr;
  A.x = const_cast<double*>(L.valuePtr());
  A.z = nullptr;
  A.stype = -1;
  A.itype = CHOLMOD_INT;
  A.xtype = CHOLMOD_REAL;
  A.dtype = CHOLMOD_DOUBLE;
  A.sorted = 1;
  A.packed = 1;
  return A;
}

/// Independent blocks: the connected components of A's graph, found from
/// the lower triangle. Components of at least kMinBlock unknowns get a
/// factor each; the smaller ones share one (still block-diagonal, so the
/// ordering keeps them apart). The split depends on the pattern alone, never
/// on the thread count, so the factors and solves do not either.
constexpr Eigen::Index kMinBlock = 4096;

int find_root(std::vector<int>& parent, int v) {
  while (parent[static_cast<std::size_t>(v)] != v) {
    int& p = parent[static_cast<std::size_t>(v)];
    p = parent[static_cast<std::size_t>(p)];
    v = p;
  }
  return v;
}

/// The unknowns of each block (ascending), the largest block first; one
/// block (empty list: every unknown) when A does not split.
std::vector<std::vector<int>> independent_blocks(const SpMat& lower) {
  const auto n = static_cast<int>(lower.rows());
  std::vector<int> parent(static_cast<std::size_t>(n));
  for (int v = 0; v < n; ++v) parent[static_cast<std::size_t>(v)] = v;
  for (int j = 0; j < n; ++j)
    for (SpMat::InnerIterator it(lower, j); it; ++it) {
      const int a = find_root(parent, static_cast<int>(it.row())), b = find_root(parent, j);
      if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
    }
  // Label components by their lowest unknown; sizes.
  std::vector<int> label(static_cast<std::size_t>(n)), size;
  for (int v = 0; v < n; ++v) {
    const int r = find_root(parent, v);
    if (r == v) {
      label[static_cast<std::size_t>(v)] = static_cast<int>(size.size());
      size.push_back(0);
    } else {
      label[static_cast<std::size_t>(v)] = label[static_cast<std::size_t>(r)];
    }
    ++size[static_cast<std::size_t>(label[static_cast<std::size_t>(v)])];
  }
  // Block of each component: its own when large, a shared one otherwise.
  std::vector<int> block_of(size.size(), -1);
  int blocks = 0, shared = -1;
  for (std::size_t c = 0; c < size.size(); ++c) {
    if (size[c] >= kMinBlock) {
      block_of[c] = blocks++;
    } else {
      if (shared < 0) shared = blocks++;
      block_of[c] = shared;
    }
  }
  if (blocks <= 1) return {{}};
  std::vector<std::vector<int>> out(static_cast<std::size_t>(blocks));
  for (int v = 0; v < n; ++v)
    out[static_cast<std::size_t>(block_of[static_cast<std::size_t>(label[static_cast<std::size_t>(v)])])]
        .push_back(v);
  std::stable_sort(out.begin(), out.end(),
                   [](const std::vector<int>& a, const std::vector<int>& b) {
                     return a.size() > b.size();
                   });
  return out;
}

/// One factor: CHOLMOD's state for one block of unknowns.
struct Block {
  cholmod_common common{};
  cholmod_factor* factor = nullptr;
  /// The factor was turned simplicial (LinearSolverOptions::many_solves):
  /// its symbolic analysis is gone, a new factorization analyses again.
  bool simplicial = false;
  /// The block's unknowns (ascending); empty when the block is the system.
  std::vector<int> index;

  Block() {
    cholmod_start(&common);
    common.print = 0;                // errors come back as SolverError
    common.error_handler = nullptr;
    common.supernodal = CHOLMOD_SUPERNODAL;
    common.final_ll = 1;
    common.quick_return_if_not_posdef = 1;
    // AMD only. CHOLMOD's default also tries METIS when AMD's fill is high
    // (it is on large meshes): that makes the analysis several times slower
    // for a smaller saving in factorization and solves, a loss for every
    // stage here (docs/performance.md).
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_AMD;
    common.postorder = 1;
  }
  ~Block() {
    free_factor();
    cholmod_finish(&common);
  }
  Block(const Block&) = delete;
  Block& operator=(const Block&) = delete;

  /// Supernodal amalgamation: a factor solved a few times amalgamates more
  /// than CHOLMOD's defaults (nrelax 4/16/48, zrelax 0.8/0.1/0.05) — larger
  /// dense blocks for BLAS, paid for with explicit zeros; on the mesh
  /// Laplacians and bi-Laplacians here its factorization is faster for a
  /// modestly larger factor. A factor for many solves keeps the defaults:
  /// every solve would pay for the zeros (docs/performance.md).
  void set_relaxation(bool many_solves) {
    const bool more = !many_solves;
    common.nrelax[0] = more ? 8 : 4;
    common.nrelax[1] = more ? 32 : 16;
    common.nrelax[2] = more ? 128 : 48;
    common.zrelax[0] = 0.8;
    common.zrelax[1] = more ? 0.2 : 0.1;
    common.zrelax[2] = more ? 0.1 : 0.05;
  }
  void free_factor() {
    if (factor != nullptr) cholmod_free_factor(&factor, &common);
    factor = nullptr;
    simplicial = false;
  }
  /// The block's part of the system's lower triangle: the system's columns
  /// of its unknowns, renumbered by `local` (an unknown's position in its
  /// block). A block's entries stay inside it, and the renumbering keeps
  /// the order, so the result is sorted lower-triangular CSC. Built for
  /// each analysis and factorization and freed after it: a split system
  /// holds no second copy of its matrix.
  SpMat extract(const SpMat& system, const std::vector<int>& local) const {
    Eigen::Index nnz = 0;
    for (int j : index) nnz += system.outerIndexPtr()[j + 1] - system.outerIndexPtr()[j];
    const auto m = static_cast<Eigen::Index>(index.size());
    SpMat out(m, m);
    out.resizeNonZeros(nnz);
    Eigen::Index k = 0;
    for (Eigen::Index c = 0; c < m; ++c) {
      out.outerIndexPtr()[c] = static_cast<int>(k);
      for (SpMat::InnerIterator it(system, index[static_cast<std::size_t>(c)]); it; ++it, ++k) {
        out.innerIndexPtr()[k] = local[static_cast<std::size_t>(it.row())];
        out.valuePtr()[k] = it.value();
      }
    }
    out.outerIndexPtr()[m] = static_cast<int>(k);
    return out;
  }
};

}  // namespace

struct CholmodSolver::Impl {
  std::vector<std::unique_ptr<Block>> blocks;
  /// Split systems: each unknown's position in its block.
  std::vector<int> local;
  int threads = 1;

  Impl() { install_allocator_hooks(); }
  /// Runs fn(block) for every block, in parallel when there are several; the
  /// first block's error (in block order, whatever the timing) is thrown.
  template <typename Fn>
  void each_block(const Fn& fn) {
    if (blocks.size() == 1) {
      fn(*blocks.front(), std::size_t{0});
      return;
    }
    std::vector<std::exception_ptr> errors(blocks.size());
    parallel_blocks(threads, blocks.size(), [&](std::size_t b) {
      try {
        fn(*blocks[b], b);
      } catch (...) {
        errors[b] = std::current_exception();
      }
    });
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
  }
};

CholmodSolver::CholmodSolver(const LinearSolverOptions& options)
    : SpdSolverBase(options), impl_(std::make_unique<Impl>()) {
  impl_->threads = resolve_threads(options.num_threads);
}
CholmodSolver::~CholmodSolver() = default;

int CholmodSolver::block_count() const {
  return size() == 0 ? 0 : static_cast<int>(impl_->blocks.size());
}

namespace {

/// " of independent block b (m of n unknowns)" for a split system.
std::string where(const Block& block, std::size_t b, std::size_t blocks, Eigen::Index n) {
  if (blocks <= 1) return "";
  return " of independent block " + std::to_string(b) + " (" + std::to_string(block.index.size()) +
         " of " + std::to_string(n) + " unknowns)";
}

void analyze_block(Block& block, const SpMat& M, Eigen::Index n, bool many_solves,
                   std::size_t b, std::size_t blocks,
                   const std::function<void(const std::string&)>& fail) {
  block.free_factor();
  cholmod_sparse A = view_lower(M);
  block.set_relaxation(many_solves);
  block.factor = cholmod_analyze(&A, &block.common);
  if (block.factor == nullptr || block.common.status < CHOLMOD_OK) {
    const int status = block.common.status;
    block.free_factor();
    fail("symbolic analysis" + where(block, b, blocks, n) + " failed (" +
         status_note(status) + ")");
  }
}

}  // namespace

void CholmodSolver::analyze_lower(const SpMat& lower) {
  auto& impl = *impl_;
  impl.blocks.clear();
  std::vector<std::vector<int>> parts = independent_blocks(lower);
  impl.local.assign(parts.size() > 1 ? static_cast<std::size_t>(lower.rows()) : 0, -1);
  for (auto& unknowns : parts) {
    auto block = std::make_unique<Block>();
    block->index = std::move(unknowns);
    for (std::size_t k = 0; k < block->index.size(); ++k)
      impl.local[static_cast<std::size_t>(block->index[k])] = static_cast<int>(k);
    impl.blocks.push_back(std::move(block));
  }
  const auto fail_with = [this](const std::string& what) { fail(what); };
  const bool many = options().many_solves;
  impl.each_block([&](Block& block, std::size_t b) {
    if (block.index.empty()) {
      analyze_block(block, lower, lower.rows(), many, b, impl.blocks.size(), fail_with);
    } else {
      const SpMat M = block.extract(lower, impl.local);
      analyze_block(block, M, lower.rows(), many, b, impl.blocks.size(), fail_with);
    }
  });
}

void CholmodSolver::factor_lower(const SpMat& lower) {
  auto& impl = *impl_;
  const auto fail_with = [this](const std::string& what) { fail(what); };
  const bool many = options().many_solves;
  const std::size_t blocks = impl.blocks.size();
  impl.each_block([&](Block& block, std::size_t b) {
    SpMat own;
    if (!block.index.empty()) own = block.extract(lower, impl.local);
    const SpMat& M = block.index.empty() ? lower : own;
    // A simplicial factor lost its analysis; a failed one has none.
    if (block.simplicial || block.factor == nullptr)
      analyze_block(block, M, lower.rows(), many, b, blocks, fail_with);
    cholmod_sparse A = view_lower(M);
    const int ok = cholmod_factorize(&A, block.factor, &block.common);
    const int status = block.common.status;
    const auto n = static_cast<size_t>(M.rows());
    if (status == CHOLMOD_NOT_POSDEF || (ok && block.factor->minor < n)) {
      fail("matrix is not positive definite (" + status_note(status) +
           ": non-positive pivot at column " + std::to_string(block.factor->minor) + " of " +
           std::to_string(n) + " in the fill-reducing order" +
           where(block, b, blocks, lower.rows()) + ")");
    }
    if (!ok || status < CHOLMOD_OK) {
      fail("numeric factorization" + where(block, b, blocks, lower.rows()) + " failed (" +
           status_note(status) + ")");
    }
    if (many && block.factor->is_super) {
      // LL' kept (to_ll = 1), simplicial, packed, monotonic.
      if (!cholmod_change_factor(CHOLMOD_REAL, 1, 0, 1, 1, block.factor, &block.common)) {
        const int s = block.common.status;
        block.free_factor();
        fail("conversion to a simplicial factor" + where(block, b, blocks, lower.rows()) +
             " failed (" + status_note(s) + ")");
      }
      block.simplicial = true;
    }
  });
}

namespace {

/// Solves block·X = B (B: the block's rows) with its factor.
Eigen::MatrixXd solve_block(Block& block, const Eigen::MatrixXd& B,
                            const std::function<void(const std::string&)>& fail) {
  cholmod_dense b{};
  b.nrow = static_cast<size_t>(B.rows());
  b.ncol = static_cast<size_t>(B.cols());
  b.nzmax = b.nrow * b.ncol;
  b.d = b.nrow;
  b.x = const_cast<double*>(B.data());  // read only
  b.z = nullptr;
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  cholmod_dense* x = cholmod_solve(CHOLMOD_A, block.factor, &b, &block.common);
  if (x == nullptr) fail("solve failed (" + status_note(block.common.status) + ")");
  Eigen::MatrixXd X = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(x->x), B.rows(),
                                                        B.cols());
  cholmod_free_dense(&x, &block.common);
  return X;
}

}  // namespace

Eigen::MatrixXd CholmodSolver::solve_factored(const Eigen::MatrixXd& B) {
  auto& impl = *impl_;
  const auto fail_with = [this](const std::string& what) { fail(what); };
  if (impl.blocks.size() == 1) return solve_block(*impl.blocks.front(), B, fail_with);
  Eigen::MatrixXd X(B.rows(), B.cols());
  impl.each_block([&](Block& block, std::size_t) {
    const Eigen::MatrixXd Xb = solve_block(block, B(block.index, Eigen::all), fail_with);
    X(block.index, Eigen::all) = Xb;  // the block's rows only
  });
  return X;
}

}  // namespace blend::solvers
