#pragma once
// Anderson acceleration of a fixed-point iteration x ← G(x) (Anderson 1965;
// Walker & Ni 2011; for local-global geometry solvers Peng et al. 2018,
// "Anderson acceleration for geometry optimization and physics simulation").
//
// With residuals f_k = G(x_k) − x_k and the last m differences
// ΔF = [f_{k−m+1} − f_{k−m}, …, f_k − f_{k−1}], ΔG likewise for G(x), the
// next iterate is
//
//     x_{k+1} = G(x_k) − ΔG θ,   θ = argmin ‖f_k − ΔF θ‖₂,
//
// i.e. the combination of the last m + 1 map values whose residual is
// smallest if G were affine (on an affine contraction with m ≥ the
// dimension it is the exact fixed point after at most dimension + 1 steps,
// like GMRES). θ comes from the m×m normal equations with the columns
// scaled to unit length and a rank-revealing (complete orthogonal) solve, so
// nearly dependent differences are dropped instead of amplified.
//
// Cost per step: O(m · size) in two fused passes over the vectors (the new
// differences, the Gram row of the new difference and ΔFᵀ f in one, the
// combination in the other), run in fixed blocks on up to `threads` threads with per-block
// partial sums added in block order, so the result is bit-identical for any
// thread count. Memory: 2m + 4 vectors of `size`.
//
// The accelerator knows nothing about the energy: callers that need a
// monotone iteration (ARAP) test the proposal and fall back to G(x_k).
#include <Eigen/Core>
#include <vector>

namespace blend::solvers {

class AndersonAccelerator {
 public:
  /// `size` unknowns, history m = `history` ≥ 1, `threads` ≥ 1 for the
  /// vector kernels. Throws std::invalid_argument otherwise.
  AndersonAccelerator(Eigen::Index size, int history, int threads = 1);

  /// Given the current iterate x_k and its image g = G(x_k), records the
  /// differences to the previous call and returns the accelerated iterate
  /// x_{k+1}. The first call after construction or reset() returns g.
  /// Throws std::invalid_argument if x or g has the wrong size.
  const Eigen::VectorXd& step(const Eigen::Ref<const Eigen::VectorXd>& x,
                              const Eigen::Ref<const Eigen::VectorXd>& g);

  /// Forgets the history (the next step() returns its g).
  void reset();

  /// Differences currently combined (0 … m).
  int history_used() const { return used_; }
  Eigen::Index size() const { return n_; }

 private:
  Eigen::Index n_;
  int m_;
  int threads_;
  int used_ = 0;     ///< columns of dF_/dG_ in use
  int next_ = 0;     ///< column the next difference goes to (circular)
  bool has_previous_ = false;
  Eigen::MatrixXd dF_, dG_;   ///< n × m differences
  Eigen::MatrixXd gram_;      ///< m × m, dF_ᵀ dF_
  Eigen::VectorXd f_prev_, g_prev_, out_;
  std::vector<double> partial_;  ///< per block, m + 1 partial dots
};

}  // namespace blend::solvers
