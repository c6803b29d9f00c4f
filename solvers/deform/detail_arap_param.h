#pragma once
#include <cmath>
// Internal to solvers/deform/: the state of an ArapParameterizer and the
// helpers its three source files share — arap_param.cpp (precompute, the
// iteration driver, distortion), arap_param_steps.cpp (local and global
// steps, line-search bound) and arap_param_init.cpp (initial maps). Not
// installed API.
#include <chrono>
#include <future>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "solvers/common/timer.h"
#include "solvers/deform/arap_param.h"

namespace blend::solvers {

namespace arap_param_detail {



/// Throws SolverError("arap_param: " + what).
[[noreturn]] void fail(const std::string& what);

/// Block size of the parallel passes: fixed, so the reduction order (block
/// partial sums added in block order) does not depend on the thread count.
inline constexpr int kBlock = 4096;

inline double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

/// Closest rotation (c, s) to J = [[a, b], [c_, d]] in Frobenius norm
/// (identity when J has no rotational part).
inline void closest_rotation(double a, double b, double c, double d, double& cs, double& sn) {
  const double p = a + d, q = c - b;
  const double h = std::sqrt(p * p + q * q);  // not std::hypot: several times slower
  if (h > 0.0) {
    cs = p / h;
    sn = q / h;
  } else {
    cs = 1.0;
    sn = 0.0;
  }
}

/// One triangle's Jacobian J = [[a, bb], [c, d]], its closest rotation
/// (cs, sn), its ARAP term A_t ‖J − R‖²_F and whether its UV area is positive.
struct TriangleFit {
  double a, bb, c, d, cs, sn, arap;
  char positive;
};

}  // namespace arap_param_detail

struct ArapParameterizer::Impl {

  ArapParamOptions opt;
  int threads = 1;
  Eigen::Index n = 0, m = 0;
  MatX3int F;
  std::vector<int> boundary;
  std::vector<double> boundary_len;  // 3-D length of boundary edge k → k+1
  double total_area = 0.0;
  std::vector<double> area;  // m
  std::vector<double> grad;  // 6m
  // Corner incidences grouped by vertex: corners inc[ptr[i] .. ptr[i+1]) are
  // (triangle t) with the weight vector A_t ∇φ_{t,k} in incw (2 per corner).
  std::vector<int> inc_ptr, inc_tri;
  std::vector<double> incw;
  /// The full stiffness (n×n) and vertex 0's column, assembled by
  /// stiffness() on first use: the plane start needs neither, and a nearly
  /// developable mesh starts within energy_tolerance.
  mutable SpMat K;
  mutable std::vector<std::pair<int, double>> pin_col;  // (vertex ≥ 1, K(v, 0))
  mutable bool has_stiffness = false;
  std::unique_ptr<LinearSolver> solver;
  /// The global system is factored (at precompute, or with the plane start
  /// at the first global step).
  bool factored = false;
  double precompute_seconds = 0.0;
  // From the last initialize().
  ArapInit init_used = ArapInit::tutte;
  int init_flipped = 0;
  double init_seconds = 0.0;
  bool initialized = false;
  // Iteration buffers (allocated once per mesh).
  std::vector<double> rot;  // 2m: cos, sin
  std::vector<char> positive, positive_new;
  std::vector<double> block_energy, block_step;
  std::vector<int> block_bad;
  Eigen::MatrixXd rhs;  // (n−1)×2
  MatX2 u_prev, u_glob;

  // ARAP + barrier state: per triangle the matrix M_t = R_t − ½μψ'(det J_t)
  // cof(J_t) of the right-hand side (4 per triangle: M00, M01, M10, M11).
  bool barrier = false;
  std::vector<double> bmat;

  /// ARAP + barrier local step: rotations, M_t, the normalised objective f
  /// (+inf when a triangle is not positive); the ARAP part in *arap.
  double local_step_barrier(const MatX2& uv, int& newly_bad, double* arap = nullptr);
  /// ARAP + barrier global step: u_glob = K⁻¹ Σ_t A_t M_t ∇φ_t (vertex 0
  /// fixed at uv(0)), the preconditioned descent direction being
  /// u_glob − uv. Returns the directional derivative of the normalised f
  /// along it, −2 dᵀKd / Σ A.
  double global_step_barrier(const MatX2& uv, SolveReport& rep);
  /// Normalised ARAP energy of uv (optimal rotations), any mode.
  double arap_energy(const MatX2& uv) const;

  // Symmetric Dirichlet (SLIM) state.
  bool sd = false;
  SpMat H;                    // 2(n−1) × 2(n−1), fixed pattern
  std::vector<int> hpos;      // 36 per triangle: value index or −1 (pinned row/col)
  std::unique_ptr<LinearSolver> sd_solver;
  std::vector<double> wS, wM;  // per triangle: S = WᵀW (3), M = S R (4)
  Eigen::VectorXd sd_rhs;      // 2(n−1)

  /// Jacobian [[a, bb], [c, d]] of triangle t's map uv (in its 2-D rest
  /// frame) and whether its signed UV area is positive. The orientation
  /// comes from the UV cross product itself (the formula of
  /// signed_uv_areas), not from det J, so both always agree.
  char jacobian(const MatX2& uv, Eigen::Index t, double& a, double& bb, double& c,
                double& d) const {
    const double* g = &grad[6 * t];
    const int i = F(t, 0), j = F(t, 1), k = F(t, 2);
    const double ux0 = uv(i, 0), uy0 = uv(i, 1), ux1 = uv(j, 0), uy1 = uv(j, 1),
                 ux2 = uv(k, 0), uy2 = uv(k, 1);
    a = ux0 * g[0] + ux1 * g[2] + ux2 * g[4];
    bb = ux0 * g[1] + ux1 * g[3] + ux2 * g[5];
    c = uy0 * g[0] + uy1 * g[2] + uy2 * g[4];
    d = uy0 * g[1] + uy1 * g[3] + uy2 * g[5];
    return arap_param_detail::cross2(ux1 - ux0, uy1 - uy0, ux2 - ux0, uy2 - uy0) > 0.0 ? 1 : 0;
  }

  /// The local fit of triangle t (jacobian, then the closest rotation).
  arap_param_detail::TriangleFit fit_triangle(const MatX2& uv, Eigen::Index t) const {
    arap_param_detail::TriangleFit f{};
    f.positive = jacobian(uv, t, f.a, f.bb, f.c, f.d);
    arap_param_detail::closest_rotation(f.a, f.bb, f.c, f.d, f.cs, f.sn);
    const double r0 = f.a - f.cs, r1 = f.bb + f.sn, r2 = f.c - f.sn, r3 = f.d - f.cs;
    f.arap = area[t] * (r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3);
    return f;
  }

  /// Fixed blocks of triangles / vertices of the parallel passes.
  int tri_blocks() const { return blocks(m); }
  int vtx_blocks() const { return blocks(n); }
  static int blocks(Eigen::Index count) {
    return static_cast<int>((count + arap_param_detail::kBlock - 1) / arap_param_detail::kBlock);
  }

  // The iteration's steps (arap_param_steps.cpp).

  /// The local step of the chosen energy (ARAP or symmetric Dirichlet).
  double local(const MatX2& uv, int& bad) {
    return sd ? local_step_sd(uv, bad) : barrier ? local_step_barrier(uv, bad) : local_step(uv, bad);
  }

  /// SLIM local step: per triangle SVD, proxy weights S, M = S R, energy
  /// (normalised SD − 4; +inf when a triangle is not positive).
  double local_step_sd(const MatX2& uv, int& newly_bad);

  /// The fixed pattern of the SLIM proxy H (vertex 0 pinned) and the
  /// position of every triangle's contribution in its values (hpos).
  void build_sd_pattern();

  /// SLIM global step: assemble the proxy, refactor (same pattern), solve.
  void global_step_sd(const MatX2& uv, SolveReport& rep);

  /// Local step at uv: rotations into `rot`, per-block energy, count of
  /// triangles that were positive (positive[t]) and are not any more;
  /// positive_new[t] = det J_t > 0. Returns the normalised energy.
  double local_step(const MatX2& uv, int& newly_bad);

  /// Global step: u_glob = argmin with the current rotations (vertex 0 fixed
  /// at uv(0)).
  void global_step(const MatX2& uv, SolveReport& rep);
  /// The end of both global steps: moves vertex 0's column of K (at its
  /// position in uv) to the right-hand side `rhs` (rows 1..n−1), solves with
  /// the factor and writes u_glob (vertex 0 kept).
  void solve_pinned(const MatX2& uv, SolveReport& rep);

  /// Largest τ in (0, +inf] keeping the positive triangles positive along
  /// u_prev + τ (u_glob − u_prev).
  double max_step();

  /// uv = u_prev + τ (u_glob − u_prev) (u_glob itself for τ = 1).
  void blend_into(MatX2& uv, double tau) const {
    if (tau == 1.0) {
      uv = u_glob;
    } else {
      uv = u_prev + tau * (u_glob - u_prev);
    }
  }

  // The initial maps (arap_param_init.cpp).

  /// The boundary loop on a circle of the same length, arc-length spaced.
  MatX2 circle_boundary() const;
  /// The minimiser of the quadratic form Q with the boundary on that circle.
  MatX2 fixed_boundary_map(const SpMat& Q) const;
  /// Tutte's embedding (uniform weights), injective for a disk.
  MatX2 tutte() const;
  /// Least-squares conformal map, two boundary vertices pinned.
  /// `converged` (optional): false when the solve did not reach its
  /// tolerance (an iterative backend); the map is then not to be used.
  MatX2 lscm(bool* converged = nullptr) const;

  /// Projection onto the area-weighted least-squares plane through the
  /// area-weighted centroid, seen from the side of the mean normal.
  MatX2 plane_projection() const;

  /// Triangles with signed UV area <= 0.
  int count_flipped(const MatX2& uv) const {
    const Eigen::VectorXd a = signed_uv_areas(F, uv);
    return static_cast<int>((a.array() <= 0.0).count());
  }

  struct InitialMap {
    MatX2 uv;
    ArapInit used = ArapInit::tutte;
    int flipped = 0;  ///< flipped triangles of the requested map
    double seconds = 0.0;
  };
  /// The requested initial map with its fallbacks: plane → LSCM → Tutte,
  /// harmonic or LSCM → Tutte.
  InitialMap initial_map() const;
  /// K (and pin_col), assembled from area and grad on the first call. Not
  /// thread-safe: precompute() calls it before any second thread starts.
  const SpMat& stiffness() const;
  /// Factors the pinned global system K_ff (vertex 0 fixed).
  void factor_global();

  MatX3d V3;  // kept for LSCM pins
  /// With threads ≥ 2, precompute() computes the initial map on a second
  /// thread while it factors the global system (both are single-threaded
  /// sparse factorizations); initialize() collects it. Declared last: it is
  /// destroyed (waited for) before the members the task reads.
  std::future<InitialMap> pending_init;
};

}  // namespace blend::solvers
