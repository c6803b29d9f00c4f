#include "solvers/deform/arap.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <sstream>
#include <utility>

#include "solvers/common/parallel.h"
#include "solvers/common/timer.h"
#include "solvers/deform/anderson.h"

namespace blend::solvers {

namespace {



[[noreturn]] void fail(const std::string& what) { throw SolverError("ARAP: " + what); }

/// One edge (j, k) of a cell, j and k indexing the cell's vertex list, with
/// its weight c and rest vector e = p_j − p_k.
struct CellEdge {
  int j, k;
  double c;
  double e[3];
};

/// One vertex v of a cell with a_v = Σ_{(v,k)} c e − Σ_{(j,v)} c e over the
/// cell's edges, so that the cell's covariance is C = Σ_v (p'_v − p'_i) a_vᵀ
/// (Σ_v a_v = 0, hence the centre can be subtracted).
struct CellVertex {
  int v;
  double a[3];
};

/// Cells with more vertices than this (non-manifold fans) gather their
/// positions into a heap buffer instead of the stack.
constexpr std::size_t kStackCellVertices = 64;

/// Vertices per block of the parallel loops. Fixed (independent of the
/// thread count) so that per-block energy sums, added in block order, give
/// the same result for any number of threads.
constexpr std::size_t kBlock = 1024;

void check_iteration_options(const ArapOptions& o) {
  if (!(o.tolerance >= 0) || !std::isfinite(o.tolerance)) {
    fail("options.tolerance must be finite and >= 0 (got " + std::to_string(o.tolerance) + ")");
  }
  if (o.max_iterations < 0) {
    fail("options.max_iterations must be >= 0 (got " + std::to_string(o.max_iterations) + ")");
  }
  if (o.anderson < 0 || o.anderson > 50) {
    fail("options.anderson must be in [0, 50] (got " + std::to_string(o.anderson) + ")");
  }
  if (o.num_threads < 0) {
    fail("options.num_threads must be >= 0 (got " + std::to_string(o.num_threads) + ")");
  }
}

bool same_structure(const ArapOptions& a, const ArapOptions& b) {
  const auto& x = a.linear_solver;
  const auto& y = b.linear_solver;
  return a.energy == b.energy && a.backend == b.backend && a.cotan.max_cot == b.cotan.max_cot &&
         a.cotan.degenerate_area_ratio == b.cotan.degenerate_area_ratio &&
         x.tolerance == y.tolerance && x.max_iterations == y.max_iterations &&
         x.refinement_threshold == y.refinement_threshold &&
         x.max_refinement_steps == y.max_refinement_steps;
}

// ---------------------------------------------------------------------------
// Closest rotation (McAdams et al. 2011 structure, exact Jacobi rotations):
// eigen-decomposition S = CᵀC = V Λ Vᵀ by cyclic Jacobi, columns sorted by
// decreasing eigenvalue with det V = +1, then B = C V = U R by Givens QR with
// det U = +1; R ≈ diag(σ1, σ2, ±σ3) and the rotation is U Vᵀ. A negative
// R33 is exactly the "flip the smallest singular vector" reflection fix, and
// rank-deficient C (a flat cell: rank 2) needs no special case because u3
// follows from u1, u2.
// ---------------------------------------------------------------------------

inline void jacobi_eigen(double S[3][3], double V[3][3]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) V[r][c] = r == c ? 1.0 : 0.0;
  constexpr int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (int sweep = 0; sweep < 12; ++sweep) {
    const double off = S[0][1] * S[0][1] + S[0][2] * S[0][2] + S[1][2] * S[1][2];
    const double diag = S[0][0] * S[0][0] + S[1][1] * S[1][1] + S[2][2] * S[2][2];
    if (!(off > 1e-28 * diag)) break;  // also stops on off == 0 and on NaN
    for (const auto& pq : pairs) {
      const int p = pq[0], q = pq[1], r = 3 - p - q;
      const double apq = S[p][q];
      if (apq == 0.0) continue;
      const double theta = (S[q][q] - S[p][p]) / (2.0 * apq);
      const double t = std::abs(theta) > 1e150
                           ? 0.5 / theta
                           : std::copysign(1.0, theta) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
      const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
      S[p][p] -= t * apq;
      S[q][q] += t * apq;
      S[p][q] = S[q][p] = 0.0;
      const double srp = S[r][p], srq = S[r][q];
      S[r][p] = S[p][r] = c * srp - s * srq;
      S[r][q] = S[q][r] = s * srp + c * srq;
      for (int k = 0; k < 3; ++k) {
        const double vp = V[k][p], vq = V[k][q];
        V[k][p] = c * vp - s * vq;
        V[k][q] = s * vp + c * vq;
      }
    }
  }
}

/// Givens rotation zeroing b against a: [c s; −s c]·[a; b] = [r; 0], r ≥ 0.
inline void givens(double a, double b, double& c, double& s) {
  // sqrt(a² + b²), not std::hypot (several times slower): the entries are
  // products of edge vectors and weights, far from overflow or underflow.
  const double r = std::sqrt(a * a + b * b);
  if (r == 0.0) {
    c = 1.0;
    s = 0.0;
  } else {
    c = a / r;
    s = b / r;
  }
}

/// From the eigen-decomposition S = CᵀC = V diag(lam) Vᵀ (V orthonormal,
/// any order and sign): sorts the pairs by decreasing eigenvalue with
/// det V = +1 (V and lam updated in place) and writes the closest rotation
/// R = U Vᵀ (row-major) from the Givens QR of C V.
inline void rotation_from_eigen(const double C[9], double V[3][3], double lam[3], double R[9]) {
  // Sort eigen-pairs by decreasing eigenvalue; each swap negates a column to
  // keep det V = +1.
  auto swap_cols = [&](int a, int b) {
    std::swap(lam[a], lam[b]);
    for (int k = 0; k < 3; ++k) {
      std::swap(V[k][a], V[k][b]);
      V[k][b] = -V[k][b];
    }
  };
  if (lam[0] < lam[1]) swap_cols(0, 1);
  if (lam[0] < lam[2]) swap_cols(0, 2);
  if (lam[1] < lam[2]) swap_cols(1, 2);
  // B = C V.
  double B[3][3];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      B[r][c] = C[3 * r] * V[0][c] + C[3 * r + 1] * V[1][c] + C[3 * r + 2] * V[2][c];
  // Givens QR: U accumulates Gᵀ so that B = U R; every G is a proper rotation.
  double U[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  auto apply = [&](int p, int q, int col) {
    double c, s;
    givens(B[p][col], B[q][col], c, s);
    for (int k = 0; k < 3; ++k) {
      const double bp = B[p][k], bq = B[q][k];
      B[p][k] = c * bp + s * bq;
      B[q][k] = -s * bp + c * bq;
      const double up = U[k][p], uq = U[k][q];  // U ← U Gᵀ
      U[k][p] = c * up + s * uq;
      U[k][q] = -s * up + c * uq;
    }
  };
  apply(0, 1, 0);
  apply(0, 2, 0);
  apply(1, 2, 1);
  // Rotation = U Vᵀ.
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R[3 * r + c] = U[r][0] * V[c][0] + U[r][1] * V[c][1] + U[r][2] * V[c][2];
}

/// S = CᵀC (symmetric, full).
inline void gram(const double C[9], double S[3][3]) {
  for (int r = 0; r < 3; ++r)
    for (int c = r; c < 3; ++c) {
      S[r][c] = C[r] * C[c] + C[3 + r] * C[3 + c] + C[6 + r] * C[6 + c];
      S[c][r] = S[r][c];
    }
}

/// R (row-major 3×3) = closest rotation to C (row-major 3×3).
inline void closest_rotation_raw(const double C[9], double R[9]) {
  double S[3][3];
  gram(C, S);
  double V[3][3];
  jacobi_eigen(S, V);
  double lam[3] = {S[0][0], S[1][1], S[2][2]};
  rotation_from_eigen(C, V, lam, R);
}

/// The closest rotation to C by Newton's method on SO(3), started from the
/// rotation Q (row-major 3×3, in/out) of the previous local step of this
/// cell, which differs from the answer by the small change of the
/// iterate. With M = Qᵀ C, f(ω) = tr((Q cay(ω))ᵀ C) has gradient g =
/// axial(M − Mᵀ) and Hessian −H, H = tr(S) I − S, S = sym(M), at ω = 0;
/// the step ω = H⁻¹ g is applied through the Cayley map cay(ω) (exactly
/// orthogonal, equal to exp([ω]×) to second order), so the convergence is
/// quadratic. Returns false, leaving Q unusable, when H is not positive
/// definite (Q is not near a maximiser) or when four steps do not
/// converge; the caller then uses the eigen-decomposition.
inline bool closest_rotation_newton(const double C[9], double Q[9]) {
  for (int step = 0; step < 4; ++step) {
    double M[9];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) M[3 * r + c] = Q[r] * C[c] + Q[3 + r] * C[3 + c] + Q[6 + r] * C[6 + c];
    const double g[3] = {M[7] - M[5], M[2] - M[6], M[3] - M[1]};
    const double tr = M[0] + M[4] + M[8];
    // H = tr(S) I − S, S = ½(M + Mᵀ); its Cholesky factor, for H ω = g.
    const double h00 = tr - M[0], h11 = tr - M[4], h22 = tr - M[8];
    const double h01 = -0.5 * (M[1] + M[3]), h02 = -0.5 * (M[2] + M[6]), h12 = -0.5 * (M[5] + M[7]);
    if (!(h00 > 0)) return false;
    const double l00 = std::sqrt(h00), l10 = h01 / l00, l20 = h02 / l00;
    const double d1 = h11 - l10 * l10;
    if (!(d1 > 0)) return false;
    const double l11 = std::sqrt(d1), l21 = (h12 - l20 * l10) / l11;
    const double d2 = h22 - l20 * l20 - l21 * l21;
    if (!(d2 > 1e-12 * tr)) return false;
    const double l22 = std::sqrt(d2);
    const double y0 = g[0] / l00, y1 = (g[1] - l10 * y0) / l11, y2 = (g[2] - l20 * y0 - l21 * y1) / l22;
    const double w2 = y2 / l22, w1 = (y1 - l21 * w2) / l11, w0 = (y0 - l10 * w1 - l20 * w2) / l00;
    // Q ← Q cay(ω), cay(ω) = I + 2/(1 + aᵀa) ([a]× + [a]×²), a = ω/2.
    const double a0 = 0.5 * w0, a1 = 0.5 * w1, a2 = 0.5 * w2;
    const double aa = a0 * a0 + a1 * a1 + a2 * a2;
    const double k = 2.0 / (1.0 + aa);
    const double G[9] = {1.0 + k * (a0 * a0 - aa), k * (a0 * a1 - a2),        k * (a0 * a2 + a1),
                         k * (a0 * a1 + a2),        1.0 + k * (a1 * a1 - aa), k * (a1 * a2 - a0),
                         k * (a0 * a2 - a1),        k * (a1 * a2 + a0),        1.0 + k * (a2 * a2 - aa)};
    double N[9];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) N[3 * r + c] = Q[3 * r] * G[c] + Q[3 * r + 1] * G[3 + c] + Q[3 * r + 2] * G[6 + c];
    for (int q = 0; q < 9; ++q) Q[q] = N[q];
    // The error after this step is of the order of the square of ω: with
    // |ω| ≤ 1e-8 it is at the rounding level of the rotation.
    if (w0 * w0 + w1 * w1 + w2 * w2 <= 1e-16) return true;
  }
  return false;
}

}  // namespace

Eigen::Matrix3d closest_rotation(const Eigen::Matrix3d& C) {
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> Cr = C;
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R;
  closest_rotation_raw(Cr.data(), R.data());
  return R;
}

// ---------------------------------------------------------------------------

struct ArapDeformer::Impl {
  // --- mesh data (precompute) ---
  ArapOptions options;
  Eigen::Index n = 0;
  /// Internally the vertices are renumbered breadth-first: order[internal] =
  /// the caller's index, rank[caller's] = internal. Everything below is in
  /// the internal numbering except `constrained` (the caller's).
  std::vector<int> order, rank;
  RowMatX3 V0;
  RowMatX3i Fi;                       ///< the faces in the internal numbering
  /// Cotangent half weights of Fi's corners (cotan_half_weights).
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> W;
  std::vector<int> vf_begin, vf_faces;  ///< per vertex, its faces (CSR)
  double alpha = 3.0;                 ///< 3 (spokes and rims) or 2 (spokes)
  /// Per vertex: its cell's data below is built. Only the cells the
  /// iterations update (active_cells) are; the others have empty ranges.
  std::vector<char> built;
  std::vector<int> cell_begin;          ///< n + 1 offsets into cell_edges
  std::vector<CellEdge> cell_edges;     ///< per cell, flat
  std::vector<int> cell_vbegin;         ///< n + 1 offsets into cell_vertices
  std::vector<CellVertex> cell_vertices;  ///< per cell, flat; the centre first
  /// Σ |c| and Σ |c| ‖e‖² over the face terms of every cell (each face
  /// edge counted once per cell it is in), for the energy's rounding floor.
  double weight_sum = 0.0;
  double rest_energy_scale = 0.0;
  SpMat K;                            ///< −L, full storage; its pattern indexes rhs_a
  std::vector<double> rhs_a;          ///< 3 per nonzero of K: a_iv / α for (row i, column v)
  Eigen::VectorXi component;          ///< component label per vertex
  int num_components = 0;

  // --- constrained set ---
  std::vector<int> constrained;
  std::vector<int> slot;              ///< ≥ 0: free index; < 0: −1 − (position in sorted set)
  std::vector<int> sorted_constrained;
  std::vector<int> free_vertices;
  std::vector<int> active_cells;      ///< cells with a free vertex in {i} ∪ N(i)
  std::vector<int> frozen_cells;      ///< cells whose vertices are all constrained
  SpMat Kfk;                          ///< free × constrained (sorted order)
  std::unique_ptr<LinearSolver> solver;
  int factorizations = 0;
  double precompute_seconds = 0.0;
  double mesh_seconds = 0.0;

  // --- per-solve scratch, kept between solves to avoid re-allocation ---
  /// Per vertex, the rotation of its cell (row-major 3×3); also the start
  /// of the next local step's Newton iteration.
  std::vector<double> R;
  std::vector<double> block_energy;
  Eigen::MatrixXd rhs;

  /// Renumbers the vertices (order, rank, V0, Fi), then the cotangent half
  /// weights W, K = −L, the vertex-face lists, the components and the
  /// energy scales; validates V and F.
  void build_operator(const Eigen::Ref<const RowMatX3>& V, const Eigen::Ref<const RowMatX3i>& F);
  /// Per-cell rest data of the cells in `cells` and their right-hand-side
  /// stencil on K's pattern; marks them built. Independent of the factor,
  /// so it can run while K_ff is factored.
  void build_cells(const std::vector<int>& cells);
  /// Splits K for the constrained set c, builds the cells it makes active
  /// and factors K_ff.
  void factor_constrained(const std::vector<int>& c);
  /// The energy of the frozen cells at P (their best rotations), evaluated
  /// from their faces: these cells are constant during a solve, so they
  /// need no cell data.
  double frozen_energy(const RowMatX3& P, int threads) const;
  /// Fits the rotations of `cells` to P and returns their energy. `warm`:
  /// R holds these cells' rotations of an earlier step, the start of
  /// Newton's method (else the eigen-decomposition runs from scratch).
  double local_step(const RowMatX3& P, const std::vector<int>& cells, int threads, bool warm);
  void assemble_rhs(const Eigen::MatrixXd& KfkY, int threads);
};

void ArapDeformer::Impl::build_operator(const Eigen::Ref<const RowMatX3>& V,
                                        const Eigen::Ref<const RowMatX3i>& F) {
  n = V.rows();
  alpha = options.energy == ArapEnergy::SpokesAndRims ? 3.0 : 2.0;
  W = cotan_half_weights(V, F, options.cotan);  // validates V, F
  order = breadth_first_order(n, F);
  rank.assign(static_cast<std::size_t>(n), 0);
  for (Eigen::Index k = 0; k < n; ++k) rank[order[k]] = static_cast<int>(k);
  V0.resize(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) V0.row(k) = V.row(order[k]);
  const Eigen::Index m = F.rows();
  Fi.resize(m, 3);
  for (Eigen::Index f = 0; f < m; ++f)
    for (int q = 0; q < 3; ++q) Fi(f, q) = rank[F(f, q)];
  K = -laplacian_from_half_weights(n, Fi, W);
  K.makeCompressed();
  component = vertex_components(n, Fi, num_components);

  vf_begin.assign(static_cast<std::size_t>(n) + 1, 0);
  for (Eigen::Index f = 0; f < m; ++f)
    for (int q = 0; q < 3; ++q) ++vf_begin[Fi(f, q) + 1];
  for (Eigen::Index i = 0; i < n; ++i) vf_begin[i + 1] += vf_begin[i];
  vf_faces.resize(static_cast<std::size_t>(vf_begin[n]));
  std::vector<int> fill(vf_begin.begin(), vf_begin.end() - 1);
  for (Eigen::Index f = 0; f < m; ++f)
    for (int q = 0; q < 3; ++q) vf_faces[fill[Fi(f, q)]++] = static_cast<int>(f);

  // Every face edge is in the cells of the face's 3 corners (spokes and
  // rims) or of its 2 end points (spokes).
  const double multiplicity = options.energy == ArapEnergy::SpokesAndRims ? 3.0 : 2.0;
  weight_sum = 0.0;
  rest_energy_scale = 0.0;
  for (Eigen::Index f = 0; f < m; ++f) {
    for (int q = 0; q < 3; ++q) {
      const double c = std::abs(W(f, q));
      const Eigen::RowVector3d e = V0.row(Fi(f, (q + 1) % 3)) - V0.row(Fi(f, (q + 2) % 3));
      weight_sum += multiplicity * c;
      rest_energy_scale += multiplicity * c * e.squaredNorm();
    }
  }
  built.assign(static_cast<std::size_t>(n), 0);
  cell_begin.assign(static_cast<std::size_t>(n) + 1, 0);
  cell_vbegin.assign(static_cast<std::size_t>(n) + 1, 0);
}

void ArapDeformer::Impl::build_cells(const std::vector<int>& cells) {
  // Cell edge tuples of the wanted cells, gathered from each cell's faces,
  // then merged per cell.
  built.assign(static_cast<std::size_t>(n), 0);
  for (int i : cells) built[i] = 1;
  struct Raw {
    int j, k;
    double c;
  };
  const bool rims = options.energy == ArapEnergy::SpokesAndRims;
  std::vector<int> count(static_cast<std::size_t>(n) + 1, 0);
  for (Eigen::Index i = 0; i < n; ++i)
    count[i + 1] = count[i] + (built[i] ? (rims ? 3 : 2) * (vf_begin[i + 1] - vf_begin[i]) : 0);
  std::vector<Raw> raw(static_cast<std::size_t>(count[n]));
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!built[i]) continue;
    int fill = count[i];
    for (int p = vf_begin[i]; p < vf_begin[i + 1]; ++p) {
      const int f = vf_faces[p];
      for (int q = 0; q < 3; ++q) {  // edge opposite corner q
        const int a = Fi(f, (q + 1) % 3), b = Fi(f, (q + 2) % 3);
        if (!rims && a != i && b != i) continue;
        raw[fill++] = Raw{std::min(a, b), std::max(a, b), W(f, q)};
      }
    }
  }
  cell_begin.assign(static_cast<std::size_t>(n) + 1, 0);
  cell_vbegin.assign(static_cast<std::size_t>(n) + 1, 0);
  cell_edges.clear();
  cell_edges.reserve(raw.size() * 2 / 3 + 16);
  cell_vertices.clear();
  cell_vertices.reserve(raw.size() / 2 + 16);
  const auto& V = V0;
  std::vector<int> local;  // the cell's vertices: the centre, then the others ascending
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!built[i]) {
      cell_begin[i + 1] = cell_begin[i];
      cell_vbegin[i + 1] = cell_vbegin[i];
      continue;
    }
    auto first = raw.begin() + count[i], last = raw.begin() + count[i + 1];
    std::sort(first, last, [](const Raw& x, const Raw& y) {
      return x.j != y.j ? x.j < y.j : x.k < y.k;
    });
    local.assign(1, static_cast<int>(i));
    for (auto it = first; it != last; ++it) {
      if (it->j != i) local.push_back(it->j);
      if (it->k != i) local.push_back(it->k);
    }
    std::sort(local.begin() + 1, local.end());
    local.erase(std::unique(local.begin() + 1, local.end()), local.end());
    auto index_of = [&](int v) {
      if (v == i) return 0;
      return static_cast<int>(std::lower_bound(local.begin() + 1, local.end(), v) - local.begin());
    };
    const std::size_t v0 = cell_vertices.size();
    for (int v : local) cell_vertices.push_back(CellVertex{v, {0, 0, 0}});
    for (auto it = first; it != last;) {
      CellEdge e{index_of(it->j), index_of(it->k), 0.0, {0, 0, 0}};
      const int gj = it->j, gk = it->k;
      for (; it != last && it->j == gj && it->k == gk; ++it) e.c += it->c;
      if (e.c == 0.0) continue;
      for (int d = 0; d < 3; ++d) e.e[d] = V(gj, d) - V(gk, d);
      for (int d = 0; d < 3; ++d) {
        cell_vertices[v0 + e.j].a[d] += e.c * e.e[d];
        cell_vertices[v0 + e.k].a[d] -= e.c * e.e[d];
      }
      cell_edges.push_back(e);
    }
    cell_begin[i + 1] = static_cast<int>(cell_edges.size());
    cell_vbegin[i + 1] = static_cast<int>(cell_vertices.size());
  }

  // Right-hand-side stencil on K's pattern: b_v = Σ_i R_i a_iv with a_iv the
  // a_v of cell i; stored divided by α.
  rhs_a.assign(static_cast<std::size_t>(K.nonZeros()) * 3, 0.0);
  const int* outer = K.outerIndexPtr();
  const int* inner = K.innerIndexPtr();
  auto entry = [&](int row, int col) -> double* {
    const int* b = inner + outer[col];
    const int* e = inner + outer[col + 1];
    const int* p = std::lower_bound(b, e, row);
    // Every cell vertex shares a face with the cell's centre, so it is in K's pattern.
    return rhs_a.data() + 3 * static_cast<std::size_t>(p - inner);
  };
  const double inv_alpha = 1.0 / alpha;
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int q = cell_vbegin[i]; q < cell_vbegin[i + 1]; ++q) {
      const CellVertex& cv = cell_vertices[q];
      double* a = entry(static_cast<int>(i), cv.v);
      for (int d = 0; d < 3; ++d) a[d] += inv_alpha * cv.a[d];
    }
  }
}

void ArapDeformer::Impl::factor_constrained(const std::vector<int>& c) {
  if (c.empty()) fail("the constrained set is empty: ARAP needs at least one constrained vertex");
  std::vector<char> is_constrained(static_cast<std::size_t>(n), 0);  // internal numbering
  std::vector<int> ci(c.size());
  for (std::size_t q = 0; q < c.size(); ++q) {
    const int i = c[q];
    if (i < 0 || i >= n) {
      fail("constrained index " + std::to_string(i) + " (entry " + std::to_string(q) +
           ") is outside [0, " + std::to_string(n) + ")");
    }
    ci[q] = rank[i];
    if (is_constrained[ci[q]]) fail("constrained index " + std::to_string(i) + " is listed twice");
    is_constrained[ci[q]] = 1;
  }
  // One constrained vertex per component (a vertex in no face is its own);
  // an error names the smallest of the caller's indices concerned.
  std::vector<char> has(static_cast<std::size_t>(num_components), 0);
  for (int i : ci) has[component[i]] = 1;
  for (Eigen::Index v = 0; v < n; ++v) {
    const int i = rank[v];
    if (!has[component[i]]) {
      const bool isolated = K.outerIndexPtr()[i + 1] == K.outerIndexPtr()[i];
      if (isolated) {
        fail("vertex " + std::to_string(v) +
             " is in no triangle and not constrained: its position is undetermined");
      }
      int size = 0;
      for (Eigen::Index u = 0; u < n; ++u) size += component[u] == component[i] ? 1 : 0;
      fail("the connected component containing vertex " + std::to_string(v) + " (" +
           std::to_string(size) +
           " vertices) has no constrained vertex: ARAP leaves its rigid motion undetermined");
    }
  }

  std::vector<int> sorted = ci;
  std::sort(sorted.begin(), sorted.end());
  if (solver && sorted == sorted_constrained) {  // same set: renumber only
    constrained = c;
    return;
  }
  // slot: free vertices numbered in increasing order, constrained ones by
  // their position in the sorted set.
  std::vector<int> new_slot(static_cast<std::size_t>(n), 0);
  std::vector<int> free_idx;
  free_idx.reserve(static_cast<std::size_t>(n) - c.size());
  for (std::size_t q = 0; q < sorted.size(); ++q) new_slot[sorted[q]] = -1 - static_cast<int>(q);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (is_constrained[i]) continue;
    new_slot[i] = static_cast<int>(free_idx.size());
    free_idx.push_back(static_cast<int>(i));
  }
  // Split K (full storage) into K_ff (lower triangle) and K_fk, column by column.
  const auto nf = static_cast<Eigen::Index>(free_idx.size());
  const auto nk = static_cast<Eigen::Index>(sorted.size());
  std::vector<Eigen::Triplet<double>> ff, fk;
  ff.reserve(static_cast<std::size_t>(K.nonZeros() / 2 + n));
  fk.reserve(sorted.size() * 8);
  std::vector<int> active, frozen;
  for (Eigen::Index col = 0; col < n; ++col) {
    const int sc = new_slot[col];
    bool any_free = sc >= 0;
    for (SpMat::InnerIterator it(K, col); it; ++it) {
      const int sr = new_slot[it.row()];
      any_free = any_free || sr >= 0;
      if (sr >= 0 && sc >= 0) {
        if (sr >= sc) ff.emplace_back(sr, sc, it.value());
      } else if (sr >= 0) {
        fk.emplace_back(sr, -1 - sc, it.value());
      }
    }
    (any_free ? active : frozen).push_back(static_cast<int>(col));
  }
  SpMat Kff(nf, nf), Kfk_new(nf, nk);
  Kff.setFromTriplets(ff.begin(), ff.end());
  Kfk_new.setFromTriplets(fk.begin(), fk.end());

  // Re-use the solver (and its symbolic analysis when the pattern is equal).
  std::unique_ptr<LinearSolver> s = std::move(solver);
  if (!s) {
    try {
      LinearSolverOptions lo = options.linear_solver;
      lo.many_solves = true;  // one factor, a 3-column solve per iteration
      if (lo.num_threads == 0) lo.num_threads = options.num_threads;
      s = make_linear_solver(options.backend, lo);
    } catch (const SolverError& e) {
      fail(e.what());
    }
  }
  // The cells the iterations update need their data; with a second thread
  // it is built while K_ff is factored (the results are the same either way).
  const bool need_cells =
      std::any_of(active.begin(), active.end(), [&](int i) { return !built[i]; });
  auto factor = [&] {
    try {
      s->factor(Kff);
    } catch (const SolverError& e) {
      fail("the constrained system K_ff (" + std::to_string(nf) + " free, " + std::to_string(nk) +
           " constrained vertices) could not be factored; it is singular when a part of the mesh "
           "is connected to the constraints only through zero-weight (degenerate) triangles: " +
           e.what());
    }
  };
  if (need_cells && resolve_threads(options.num_threads) >= 2) {
    auto pending = std::async(std::launch::async, [&] { build_cells(active); });
    try {
      factor();
    } catch (...) {
      pending.wait();
      throw;
    }
    pending.get();
  } else {
    if (need_cells) build_cells(active);
    factor();
  }
  ++factorizations;
  constrained = c;
  sorted_constrained = std::move(sorted);
  slot = std::move(new_slot);
  free_vertices = std::move(free_idx);
  active_cells = std::move(active);
  frozen_cells = std::move(frozen);
  Kfk = std::move(Kfk_new);
  solver = std::move(s);
}

double ArapDeformer::Impl::local_step(const RowMatX3& P, const std::vector<int>& cells,
                                      int threads, bool warm) {
  const std::size_t num_blocks = (cells.size() + kBlock - 1) / kBlock;
  if (block_energy.size() < num_blocks) block_energy.resize(num_blocks);
  const double* X = P.data();
  parallel_blocks(threads, num_blocks, [&](std::size_t b) {
    const std::size_t end = std::min(cells.size(), (b + 1) * kBlock);
    double stack[3 * kStackCellVertices];
    std::vector<double> heap;
    double energy = 0.0;
    for (std::size_t q = b * kBlock; q < end; ++q) {
      const int i = cells[q];
      // The cell's deformed positions relative to its centre, gathered once.
      const CellVertex* vfirst = cell_vertices.data() + cell_vbegin[i];
      const auto nv = static_cast<std::size_t>(cell_vbegin[i + 1] - cell_vbegin[i]);
      double* Q = stack;
      if (nv > kStackCellVertices) {
        heap.resize(3 * nv);
        Q = heap.data();
      }
      const double* pi = X + 3 * static_cast<std::size_t>(i);
      double C[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      for (std::size_t l = 0; l < nv; ++l) {
        const CellVertex& cv = vfirst[l];
        const double* pv = X + 3 * static_cast<std::size_t>(cv.v);
        double* ql = Q + 3 * l;
        for (int r = 0; r < 3; ++r) ql[r] = pv[r] - pi[r];
        for (int r = 0; r < 3; ++r)
          for (int s = 0; s < 3; ++s) C[3 * r + s] += ql[r] * cv.a[s];
      }
      double* Rm = R.data() + 9 * static_cast<std::size_t>(i);
      if (!warm || !closest_rotation_newton(C, Rm)) closest_rotation_raw(C, Rm);
      // E_i summed from the residuals (no cancellation when the cell is
      // nearly rigid); the positions are already local.
      const CellEdge* first = cell_edges.data() + cell_begin[i];
      const CellEdge* last = cell_edges.data() + cell_begin[i + 1];
      double cell_energy = 0.0;
      for (const CellEdge* e = first; e != last; ++e) {
        const double* qj = Q + 3 * e->j;
        const double* qk = Q + 3 * e->k;
        double sq = 0.0;
        for (int r = 0; r < 3; ++r) {
          const double res = (qj[r] - qk[r]) -
                             (Rm[3 * r] * e->e[0] + Rm[3 * r + 1] * e->e[1] + Rm[3 * r + 2] * e->e[2]);
          sq += res * res;
        }
        cell_energy += e->c * sq;
      }
      energy += cell_energy;
    }
    block_energy[b] = energy;
  });
  double total = 0.0;
  for (std::size_t b = 0; b < num_blocks; ++b) total += block_energy[b];
  return total;
}

double ArapDeformer::Impl::frozen_energy(const RowMatX3& P, int threads) const {
  const std::size_t num_blocks = (frozen_cells.size() + kBlock - 1) / kBlock;
  std::vector<double> energies(num_blocks, 0.0);
  const bool rims = options.energy == ArapEnergy::SpokesAndRims;
  const int* Fp = Fi.data();
  const double* Wp = W.data();
  const double* X0 = V0.data();
  const double* X = P.data();
  parallel_blocks(threads, num_blocks, [&](std::size_t b) {
    const std::size_t end = std::min(frozen_cells.size(), (b + 1) * kBlock);
    // The cell's terms: every edge of its faces (rims) or the two edges of
    // each face that meet at i (spokes), each with its face's weight; per
    // term its weight, rest edge and deformed edge.
    constexpr int kTerm = 7;
    double stack[kTerm * 3 * kStackCellVertices];
    std::vector<double> heap;
    double energy = 0.0;
    for (std::size_t q = b * kBlock; q < end; ++q) {
      const int i = frozen_cells[q];
      const auto nfaces = static_cast<std::size_t>(vf_begin[i + 1] - vf_begin[i]);
      double* terms = stack;
      if (nfaces > kStackCellVertices) {
        heap.resize(kTerm * 3 * nfaces);
        terms = heap.data();
      }
      std::size_t nt = 0;
      double C[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      for (int p = vf_begin[i]; p < vf_begin[i + 1]; ++p) {
        const int* tri = Fp + 3 * static_cast<std::size_t>(vf_faces[p]);
        const double* w = Wp + 3 * static_cast<std::size_t>(vf_faces[p]);
        for (int k = 0; k < 3; ++k) {
          const int a = tri[(k + 1) % 3], c = tri[(k + 2) % 3];
          if (!rims && a != i && c != i) continue;
          double* t = terms + kTerm * nt++;
          t[0] = w[k];
          const double* ra = X0 + 3 * static_cast<std::size_t>(a);
          const double* rc = X0 + 3 * static_cast<std::size_t>(c);
          const double* pa = X + 3 * static_cast<std::size_t>(a);
          const double* pc = X + 3 * static_cast<std::size_t>(c);
          for (int r = 0; r < 3; ++r) {
            t[1 + r] = ra[r] - rc[r];
            t[4 + r] = pa[r] - pc[r];
          }
          for (int r = 0; r < 3; ++r)
            for (int s = 0; s < 3; ++s) C[3 * r + s] += t[0] * t[4 + r] * t[1 + s];
        }
      }
      double Rm[9];
      closest_rotation_raw(C, Rm);
      for (std::size_t k = 0; k < nt; ++k) {
        const double* t = terms + kTerm * k;
        double sq = 0.0;
        for (int r = 0; r < 3; ++r) {
          const double res = t[4 + r] - (Rm[3 * r] * t[1] + Rm[3 * r + 1] * t[2] + Rm[3 * r + 2] * t[3]);
          sq += res * res;
        }
        energy += t[0] * sq;
      }
    }
    energies[b] = energy;
  });
  double total = 0.0;
  for (double e : energies) total += e;
  return total;
}

void ArapDeformer::Impl::assemble_rhs(const Eigen::MatrixXd& KfkY, int threads) {
  const auto nf = free_vertices.size();
  const std::size_t num_blocks = (nf + kBlock - 1) / kBlock;
  const int* outer = K.outerIndexPtr();
  const int* inner = K.innerIndexPtr();
  const bool has_known = KfkY.size() != 0;
  parallel_blocks(threads, num_blocks, [&](std::size_t b) {
    const std::size_t end = std::min(nf, (b + 1) * kBlock);
    for (std::size_t f = b * kBlock; f < end; ++f) {
      const int v = free_vertices[f];
      double acc[3] = {0, 0, 0};
      for (int p = outer[v]; p < outer[v + 1]; ++p) {
        const double* Ri = R.data() + 9 * static_cast<std::size_t>(inner[p]);
        const double* a = rhs_a.data() + 3 * static_cast<std::size_t>(p);
        for (int r = 0; r < 3; ++r) acc[r] += Ri[3 * r] * a[0] + Ri[3 * r + 1] * a[1] + Ri[3 * r + 2] * a[2];
      }
      const auto fi = static_cast<Eigen::Index>(f);
      for (int r = 0; r < 3; ++r) rhs(fi, r) = has_known ? acc[r] - KfkY(fi, r) : acc[r];
    }
  });
}

// ---------------------------------------------------------------------------

ArapDeformer::ArapDeformer() = default;
ArapDeformer::~ArapDeformer() = default;
ArapDeformer::ArapDeformer(ArapDeformer&&) noexcept = default;
ArapDeformer& ArapDeformer::operator=(ArapDeformer&&) noexcept = default;

void ArapDeformer::precompute(const Eigen::Ref<const RowMatX3>& V0,
                              const Eigen::Ref<const RowMatX3i>& F,
                              const std::vector<int>& constrained, const ArapOptions& options) {
  const Timer t0;
  impl_.reset();
  check_iteration_options(options);
  if (V0.rows() == 0) fail("V0 has no vertices");
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  try {
    impl->build_operator(V0, F);
  } catch (const SolverError& e) {
    const std::string what = e.what();
    if (what.rfind("ARAP: ", 0) == 0) throw;
    fail(what);  // cotan validation errors, re-prefixed
  }
  impl->mesh_seconds = t0.seconds();
  impl->factor_constrained(constrained);
  impl->precompute_seconds = t0.seconds();
  impl_ = std::move(impl);
}

void ArapDeformer::set_constrained(const std::vector<int>& constrained) {
  if (!impl_) fail("set_constrained() called before a successful precompute()");
  const Timer t0;
  try {
    impl_->factor_constrained(constrained);
  } catch (...) {
    impl_.reset();
    throw;
  }
  impl_->precompute_seconds = impl_->mesh_seconds + t0.seconds();
}

void ArapDeformer::set_options(const ArapOptions& options) {
  if (!impl_) fail("set_options() called before a successful precompute()");
  check_iteration_options(options);
  if (!same_structure(options, impl_->options)) {
    fail("set_options() can only change tolerance, max_iterations, anderson and num_threads; "
         "energy, "
         "backend, linear_solver and cotan need a new precompute()");
  }
  impl_->options.tolerance = options.tolerance;
  impl_->options.max_iterations = options.max_iterations;
  impl_->options.anderson = options.anderson;
  impl_->options.num_threads = options.num_threads;
}

ArapResult ArapDeformer::solve(const Eigen::Ref<const RowMatX3>& targets,
                               const Eigen::Ref<const RowMatX3>& initial_guess) {
  if (!impl_) fail("solve() called before a successful precompute()");
  Impl& d = *impl_;
  const Timer t_start;
  const auto nk = static_cast<Eigen::Index>(d.constrained.size());
  if (targets.rows() != nk) {
    fail("targets has " + std::to_string(targets.rows()) +
         " rows, expected one per constrained vertex (" + std::to_string(nk) + ")");
  }
  if (!targets.allFinite()) {
    for (Eigen::Index k = 0; k < nk; ++k)
      if (!targets.row(k).allFinite())
        fail("target " + std::to_string(k) + " (vertex " + std::to_string(d.constrained[k]) +
             ") is not finite");
  }
  if (initial_guess.rows() != 0 && initial_guess.rows() != d.n) {
    fail("initial_guess has " + std::to_string(initial_guess.rows()) + " rows, expected " +
         std::to_string(d.n) + " (#V) or none");
  }
  if (!initial_guess.allFinite()) fail("initial_guess has non-finite entries");

  const int threads = resolve_threads(d.options.num_threads);
  ArapResult result;
  result.precompute_seconds = d.precompute_seconds;
  RowMatX3 P;  // internal numbering
  if (initial_guess.rows() != 0) {
    P.resize(d.n, 3);
    for (Eigen::Index k = 0; k < d.n; ++k) P.row(k) = initial_guess.row(d.order[k]);
  } else {
    P = d.V0;
  }
  Eigen::MatrixXd Y(nk, 3);  // targets in sorted-constrained order
  for (Eigen::Index k = 0; k < nk; ++k) {
    const int v = d.rank[d.constrained[k]];
    P.row(v) = targets.row(k);
    Y.row(-1 - d.slot[v]) = targets.row(k);
  }
  const Eigen::MatrixXd KfkY = d.Kfk * Y;
  d.R.assign(9 * static_cast<std::size_t>(d.n), 0.0);
  d.rhs.resize(static_cast<Eigen::Index>(d.free_vertices.size()), 3);

  // Rounding floor of the energy: residuals of size 64·ε·(edge + position scale).
  const double rho = std::max(P.cwiseAbs().maxCoeff(), 0.0);
  const double eps64 = 64.0 * std::numeric_limits<double>::epsilon();
  const double floor = eps64 * eps64 * (d.rest_energy_scale + d.weight_sum * rho * rho);

  // Cells with only constrained vertices keep their rotation and energy.
  Timer t_local;
  const double frozen_energy = d.frozen_energy(P, threads);
  double energy = frozen_energy + d.local_step(P, d.active_cells, threads, false);
  result.local_step_seconds += t_local.seconds();
  result.energy.push_back(energy);
  result.converged = std::abs(energy) <= floor;
  const bool has_free = !d.free_vertices.empty();
  // Anderson acceleration works on the free positions, column-major (all x,
  // then y, then z), the layout of the global step's solution.
  const auto nf = static_cast<Eigen::Index>(d.free_vertices.size());
  std::unique_ptr<AndersonAccelerator> anderson;
  Eigen::VectorXd x_cur;  // the accepted iterate's free positions
  if (d.options.anderson > 0 && has_free && d.options.max_iterations > 0) {
    anderson = std::make_unique<AndersonAccelerator>(3 * nf, d.options.anderson, threads);
    x_cur.resize(3 * nf);
    for (Eigen::Index f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) x_cur[c * nf + f] = P(d.free_vertices[f], c);
  }
  auto scatter = [&](const double* cols) {
    for (Eigen::Index f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) P(d.free_vertices[f], c) = cols[c * nf + f];
  };
  for (int it = 0; it < d.options.max_iterations && !result.converged && has_free; ++it) {
    const Timer t_it;
    d.assemble_rhs(KfkY, threads);
    const Eigen::MatrixXd Xf = d.solver->solve(d.rhs);
    result.max_relative_residual =
        std::max(result.max_relative_residual, d.solver->last_report().relative_residual);
    const double previous = energy;
    // The next iterate: the global step's solution, or its Anderson
    // extrapolation when there is a history.
    const Eigen::Map<const Eigen::VectorXd> g(Xf.data(), 3 * nf);
    const double* next = Xf.data();
    bool extrapolated = false;
    if (anderson) {
      const Eigen::VectorXd& proposal = anderson->step(x_cur, g);
      extrapolated = anderson->history_used() > 0;
      next = proposal.data();
    }
    scatter(next);
    result.global_step_seconds += t_it.seconds();
    t_local.restart();
    energy = frozen_energy + d.local_step(P, d.active_cells, threads, true);
    if (extrapolated && !(energy < previous)) {
      // Safeguard: the plain global step never raises the energy.
      ++result.anderson_rejected;
      next = Xf.data();
      scatter(next);
      energy = frozen_energy + d.local_step(P, d.active_cells, threads, true);
    }
    result.local_step_seconds += t_local.seconds();
    if (anderson) x_cur = Eigen::Map<const Eigen::VectorXd>(next, 3 * nf);
    result.energy.push_back(energy);
    result.iterations = it + 1;
    result.iteration_seconds.push_back(t_it.seconds());
    if (std::abs(energy) <= floor ||
        std::abs(previous - energy) <= d.options.tolerance * std::abs(previous)) {
      result.converged = true;
    }
  }
  if (!has_free) result.converged = true;
  result.positions.resize(d.n, 3);
  for (Eigen::Index k = 0; k < d.n; ++k) result.positions.row(d.order[k]) = P.row(k);
  result.solve_seconds = t_start.seconds();
  return result;
}

bool ArapDeformer::ready() const { return impl_ != nullptr; }

const std::vector<int>& ArapDeformer::constrained() const {
  static const std::vector<int> none;
  return impl_ ? impl_->constrained : none;
}

const ArapOptions& ArapDeformer::options() const {
  static const ArapOptions defaults;
  return impl_ ? impl_->options : defaults;
}

Eigen::Index ArapDeformer::num_vertices() const { return impl_ ? impl_->n : 0; }

int ArapDeformer::factorization_count() const { return impl_ ? impl_->factorizations : 0; }

double ArapDeformer::precompute_seconds() const { return impl_ ? impl_->precompute_seconds : 0.0; }

ArapResult arap_deform(const Eigen::Ref<const RowMatX3>& V0, const Eigen::Ref<const RowMatX3i>& F,
                       const std::vector<int>& constrained,
                       const Eigen::Ref<const RowMatX3>& targets,
                       const Eigen::Ref<const RowMatX3>& initial_guess,
                       const ArapOptions& options) {
  ArapDeformer deformer;
  deformer.precompute(V0, F, constrained, options);
  return deformer.solve(targets, initial_guess);
}

}  // namespace blend::solvers
