#include "solvers/linear/cholmod_solver.h"

#include <cholmod.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <mutex>
#include <string>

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

}  // namespace

struct CholmodSolver::Impl {
  cholmod_common common{};
  cholmod_factor* factor = nullptr;
  /// The factor was turned simplicial (LinearSolverOptions::many_solves):
  /// its symbolic analysis is gone, a new factorization analyses again.
  bool simplicial = false;

  Impl() {
    install_allocator_hooks();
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
  ~Impl() {
    free_factor();
    cholmod_finish(&common);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void free_factor() {
    if (factor != nullptr) cholmod_free_factor(&factor, &common);
    factor = nullptr;
    simplicial = false;
  }
};

CholmodSolver::CholmodSolver(const LinearSolverOptions& options)
    : SpdSolverBase(options), impl_(std::make_unique<Impl>()) {}
CholmodSolver::~CholmodSolver() = default;

void CholmodSolver::analyze_lower(const SpMat& lower) {
  impl_->free_factor();
  cholmod_sparse A = view_lower(lower);
  impl_->set_relaxation(options().many_solves);
  impl_->factor = cholmod_analyze(&A, &impl_->common);
  if (impl_->factor == nullptr || impl_->common.status < CHOLMOD_OK) {
    const int status = impl_->common.status;
    impl_->free_factor();
    fail("symbolic analysis failed (" + status_note(status) + ")");
  }
}

void CholmodSolver::factor_lower(const SpMat& lower) {
  if (impl_->simplicial) analyze_lower(lower);
  cholmod_sparse A = view_lower(lower);
  const int ok = cholmod_factorize(&A, impl_->factor, &impl_->common);
  const int status = impl_->common.status;
  const auto n = static_cast<size_t>(lower.rows());
  if (status == CHOLMOD_NOT_POSDEF || (ok && impl_->factor->minor < n)) {
    fail("matrix is not positive definite (" + status_note(status) +
         ": non-positive pivot at column " + std::to_string(impl_->factor->minor) + " of " +
         std::to_string(n) + " in the fill-reducing order)");
  }
  if (!ok || status < CHOLMOD_OK) {
    fail("numeric factorization failed (" + status_note(status) + ")");
  }
  if (options().many_solves && impl_->factor->is_super) {
    // LL' kept (to_ll = 1), simplicial, packed, monotonic.
    if (!cholmod_change_factor(CHOLMOD_REAL, 1, 0, 1, 1, impl_->factor, &impl_->common)) {
      const int s = impl_->common.status;
      impl_->free_factor();
      fail("conversion to a simplicial factor failed (" + status_note(s) + ")");
    }
    impl_->simplicial = true;
  }
}

Eigen::MatrixXd CholmodSolver::solve_factored(const Eigen::MatrixXd& B) {
  cholmod_dense b{};
  b.nrow = static_cast<size_t>(B.rows());
  b.ncol = static_cast<size_t>(B.cols());
  b.nzmax = b.nrow * b.ncol;
  b.d = b.nrow;
  b.x = const_cast<double*>(B.data());  // read only
  b.z = nullptr;
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  cholmod_dense* x = cholmod_solve(CHOLMOD_A, impl_->factor, &b, &impl_->common);
  if (x == nullptr) fail("solve failed (" + status_note(impl_->common.status) + ")");
  Eigen::MatrixXd X = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(x->x), B.rows(),
                                                        B.cols());
  cholmod_free_dense(&x, &impl_->common);
  return X;
}

}  // namespace blend::solvers
