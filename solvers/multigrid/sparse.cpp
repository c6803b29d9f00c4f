// Sparse building blocks of the multigrid setup (detail_sparse.h).
#include <cmath>
#include <cstdint>
#include <utility>

#include <sys/mman.h>

#include "solvers/multigrid/detail_sparse.h"

namespace blend::solvers::mg_detail {

void advise_huge_pages(void* p, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (bytes < 4 * kHuge) return;
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t first = (a + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t last = (a + bytes) & ~(kHuge - 1);
  if (last > first) (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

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
  for (Index j = 0; j < keep.count; ++j)
    starts[static_cast<std::size_t>(j) + 1] += starts[static_cast<std::size_t>(j)];
  return starts;
}

SpMat full_from_lower(const SpMat& lower, const std::vector<int>& new_of_old, int threads,
                      Index first, Index count) {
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
    parallel_ranges(threads, n, 2, [&](Index s, Index e) {
      std::vector<std::pair<int, double>> col;
      for (Index j = s; j < e; ++j) {
        col.clear();
        for (int p = outer[j]; p < outer[j + 1]; ++p) col.emplace_back(inner[p], val[p]);
        std::sort(col.begin(), col.end(),
                  [](const auto& a, const auto& b) { return a.first < b.first; });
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

Eigen::VectorXd diagonal(const SpMat& A) {
  Eigen::VectorXd d = Eigen::VectorXd::Zero(A.rows());
  for (Index j = 0; j < A.outerSize(); ++j) {
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      if (it.row() == j) d[j] = it.value();
    }
  }
  return d;
}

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

}  // namespace blend::solvers::mg_detail
