// Galerkin coarse operators Pᵀ A P of the multigrid setup (detail_setup.h).
#include "solvers/multigrid/detail_setup.h"

namespace blend::solvers::mg_detail {

namespace {

/// The Galerkin product's columns: make_form() gives each chunk of columns
/// a callable form(J, w) that accumulates w = A p_J (p_J column J of P); the
/// column's lower part is then Pᵀ w restricted to rows ≥ J (rows of P from
/// Pr), and the result is mirrored to the full matrix.
template <class MakeForm>
SpMat galerkin_columns(Index n, const RowSpMat& Pr, int threads, MakeForm&& make_form) {
  const Index nc = Pr.cols();
  const SpMat lower =
      assemble_lines<SpMat>(nc, nc, threads, [&](Index s, Index e, SparseLines& out) {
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
  return full_from_lower(lower, {}, threads);
}

}  // namespace

SpMat galerkin(const SpMat& A, const SpMat& P, const RowSpMat& Pr, int threads) {
  return galerkin_columns(A.rows(), Pr, threads, [&] {
    return [&](Index J, SparseAccumulator& w) {
      for (SpMat::InnerIterator p(P, J); p; ++p)
        for (SpMat::InnerIterator a(A, p.row()); a; ++a) w.add(a.row(), a.value() * p.value());
    };
  });
}

SpMat galerkin_smoothed(const SpMat& A, const Eigen::VectorXd& inv_diag, double omega,
                        const SpMat& T, const RowSpMat& Pr, int threads) {
  const Index n = A.rows();
  return galerkin_columns(n, Pr, threads, [&] {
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

}  // namespace blend::solvers::mg_detail
