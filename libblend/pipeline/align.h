#pragma once
// 2-D alignment of corresponding point sets (paper §3.2, eq. 13; DESIGN.md
// stage 6): find f with f(a_i) ≈ c_i for source references a_i (patch UV)
// and target references c_i (base UV), then apply f to every patch vertex.
//
//   procrustes_2d   weighted least squares over proper rigid motions
//                   f(x) = R x + t, det R = +1 (no mirror), closed form:
//                   with centroids ā, c̄ and centred a', c',
//                   θ = atan2(Σ w a'×c', Σ w a'·c'), t = c̄ − R ā.
//   align_2d        Ceres (Levenberg–Marquardt, dense QR) over a model with
//                   a stretch allowance (AlignModel), a stretch penalty of
//                   weight λ and an optional robust loss on each reference:
//
//     minimise  Σ_i w_i ρ(‖f(a_i) − c_i‖²)  +  λ · W · ℓ² · P(f)
//
//   with W = Σ w_i, ℓ the weighted RMS distance of the sources from their
//   centroid ("spread") and P a dimensionless stretch measure, so λ is
//   scale-free: λ = 1 makes a unit log-stretch cost as much as moving every
//   reference by ℓ.
//
//     rigid    f(x) = R x + t                     (P = 0; = procrustes_2d)
//     scale    f(x) = e^m R x + t                 P = 2 m²
//     stretch  f(x) = R S x + t, S = exp([[m+p, b], [b, m−p]]) symmetric
//              positive definite (anisotropic)    P = ‖log S‖²_F = 2(m²+p²+b²)
//     warp     f(x) = R (x + d(x)) + t, d bilinear on a (cells+1)² control
//              grid over the patch UV box          P = mean over grid edges of
//              ‖Δd‖²/h² (membrane strain); grid node 0 is held at d = 0
//              (a constant d is a translation)
//
//   λ → ∞ (or model rigid) reproduces procrustes_2d; λ = 0 gives the free
//   model: the similarity / affine least-squares fit, and for the warp an
//   interpolating map that matches every reference exactly when each grid
//   cell holds at most a few references (the paper's "allow the thin-plate
//   to stretch to match the imposed allocations").
//
// Determinacy. In 2-D a rotation is determined by two distinct points, so
// rigid and scale accept collinear references; they refuse coincident ones
// (spread 0: the rotation is undetermined). stretch and warp also refuse
// (nearly) collinear references (aspect < collinear_tolerance): the stretch
// across their line would be undetermined. Callers that want stricter rules
// (e.g. placement refusing nearly collinear references for every model)
// test reference_spread() themselves.
//
// Errors: SolverError, message prefixed "align: ": fewer than 2 references,
// source/target/weight sizes differ, non-finite coordinates, a weight that
// is negative or not finite, all weights zero, coincident sources or
// targets (rotation undetermined), collinear sources for stretch / warp,
// invalid options.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "solvers/linear/solver_error.h"

namespace blend::solvers {

/// n×2 planar points, row-major (same type as in arap_param.h).
using MatX2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

/// A planar map x ↦ linear · (x + d(x)) + translation, d a bilinear
/// displacement on a regular grid (none when warp_cells is 0). Outside the
/// grid's box d is evaluated at the nearest point of the box.
struct Transform2 {
  Eigen::Matrix2d linear = Eigen::Matrix2d::Identity();  ///< R, e^m R or R S
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();
  // Warp (empty unless the model is warp).
  Eigen::AlignedBox2d warp_box;  ///< grid box
  int warp_cells = 0;            ///< cells per side; nodes (cells+1)², row-major in y
  MatX2 warp_nodes;              ///< displacement per node, ((cells+1)²)×2

  bool has_warp() const { return warp_cells > 0; }
  /// The displacement d(x) (zero without warp).
  Eigen::Vector2d displacement(const Eigen::Vector2d& x) const;
  Eigen::Vector2d apply(const Eigen::Vector2d& x) const;
  /// Applies to every row of P (n×2).
  MatX2 apply_rows(const Eigen::Ref<const MatX2>& P) const;
};

/// Weighted spread of the source references: rms = sqrt(Σ w ‖a − ā‖² / W),
/// aspect = sqrt(λ_min/λ_max) of their weighted covariance (0: collinear,
/// 1: isotropic).
struct ReferenceSpread {
  double rms = 0.0;
  double aspect = 0.0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
};
/// Throws on the size / finiteness / weight errors listed above. `weights`
/// empty: all 1.
ReferenceSpread reference_spread(const Eigen::Ref<const MatX2>& source,
                                 const Eigen::VectorXd& weights = {});

struct ProcrustesResult {
  Transform2 transform;  ///< linear = R (det +1)
  double angle = 0.0;    ///< rotation angle in radians, (−π, π]
  /// Weighted RMS residual sqrt(Σ w ‖f(a)−c‖² / W) and the largest one.
  double rms = 0.0, max_residual = 0.0;
  ReferenceSpread spread;
};

/// Weighted 2-D Procrustes: source, target k×2 (k ≥ 2), weights k (≥ 0,
/// not all 0) or empty (all 1).
ProcrustesResult procrustes_2d(const Eigen::Ref<const MatX2>& source,
                               const Eigen::Ref<const MatX2>& target,
                               const Eigen::VectorXd& weights = {});

enum class AlignModel { rigid, scale, stretch, warp };
enum class AlignLoss {
  squared,  ///< plain least squares
  huber,    ///< ρ(s) = s for √s ≤ a, 2a√s − a² beyond
  cauchy,   ///< ρ(s) = a² log(1 + s/a²)
};
std::string to_string(AlignModel model);
std::string to_string(AlignLoss loss);

struct AlignOptions {
  AlignModel model = AlignModel::rigid;
  /// λ ≥ 0 (finite): the stretch penalty weight (see the header comment).
  double stretch_weight = 1.0;
  AlignLoss loss = AlignLoss::squared;
  /// Robust-loss scale a, relative to the sources' RMS spread ℓ (> 0):
  /// references farther than a·ℓ from their target count as outliers.
  double loss_scale = 0.02;
  /// warp: cells per side of the control grid (in [1, 64]).
  int warp_cells = 4;
  /// warp: the grid's box, normally the bounding box of all patch UV
  /// vertices; empty: the sources' bounding box. Must contain the sources.
  Eigen::AlignedBox2d warp_box{};
  /// stretch / warp: refuse sources whose aspect is below this (in [0, 1)).
  double collinear_tolerance = 1e-3;
  int max_iterations = 200;  ///< Ceres iterations (≥ 1)
  /// Start from procrustes_2d (else from the identity map).
  bool init_from_procrustes = true;
};

struct AlignResult {
  Transform2 transform;
  double angle = 0.0;  ///< rotation angle (radians)
  /// Uniform scale e^m (1 for rigid / warp); for stretch sqrt(det S).
  double scale = 1.0;
  /// Symmetric stretch S (identity unless stretch; e^m I for scale).
  Eigen::Matrix2d stretch = Eigen::Matrix2d::Identity();
  Eigen::VectorXd residuals;  ///< ‖f(a_i) − c_i‖ per reference
  double rms = 0.0;           ///< sqrt(Σ w r² / W)
  double max_residual = 0.0;
  ReferenceSpread spread;
  double initial_cost = 0.0, final_cost = 0.0;  ///< Ceres' ½ Σ ρ(...)
  int iterations = 0;
  bool converged = false;  ///< Ceres reached a convergence criterion
  std::string message;     ///< Ceres' termination message
  double seconds = 0.0;
};

/// Ceres alignment (source, target, weights as for procrustes_2d).
AlignResult align_2d(const Eigen::Ref<const MatX2>& source, const Eigen::Ref<const MatX2>& target,
                     const Eigen::VectorXd& weights = {}, const AlignOptions& options = {});

}  // namespace blend::solvers
