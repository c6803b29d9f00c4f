#include "libblend/pipeline/align.h"

#include <ceres/ceres.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "solvers/common/timer.h"
#include "solvers/linear/solver_error.h"

namespace blend::solvers {

namespace {

[[noreturn]] void fail(const std::string& what) { throw SolverError("align: " + what); }

Eigen::Matrix2d rotation(double theta) {
  Eigen::Matrix2d R;
  R << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  return R;
}

/// Validated, normalised weights (all 1 when empty).
Eigen::VectorXd check_inputs(const Eigen::Ref<const MatX2>& source,
                             const Eigen::Ref<const MatX2>* target,
                             const Eigen::VectorXd& weights) {
  const Eigen::Index k = source.rows();
  if (target != nullptr && target->rows() != k) {
    fail(std::to_string(k) + " source references but " + std::to_string(target->rows()) +
         " targets");
  }
  if (k < 2) {
    fail("fewer than 2 references (" + std::to_string(k) +
         "): at least 2 distinct points are needed to determine a rotation");
  }
  if (!source.allFinite()) fail("source references have non-finite coordinates");
  if (target != nullptr && !target->allFinite())
    fail("target references have non-finite coordinates");
  Eigen::VectorXd w = weights.size() == 0 ? Eigen::VectorXd::Ones(k) : weights;
  if (w.size() != k) {
    fail(std::to_string(w.size()) + " weights for " + std::to_string(k) + " references");
  }
  for (Eigen::Index i = 0; i < k; ++i) {
    if (!std::isfinite(w[i]) || w[i] < 0.0) {
      fail("weight " + std::to_string(i) + " is negative or not finite");
    }
  }
  if (!(w.sum() > 0.0)) fail("all weights are zero");
  return w;
}

ReferenceSpread spread_of(const Eigen::Ref<const MatX2>& P, const Eigen::VectorXd& w) {
  ReferenceSpread s;
  const double W = w.sum();
  s.centroid = (P.transpose() * w) / W;
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const Eigen::Vector2d d = P.row(i).transpose() - s.centroid;
    C += w[i] * d * d.transpose();
  }
  C /= W;
  s.rms = std::sqrt(std::max(0.0, C.trace()));
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  const double lmax = std::max(es.eigenvalues()[1], 0.0);
  const double lmin = std::max(es.eigenvalues()[0], 0.0);
  s.aspect = lmax > 0.0 ? std::sqrt(lmin / lmax) : 0.0;
  return s;
}

/// Throws when the points coincide (spread negligible against their size).
void require_spread(const Eigen::Ref<const MatX2>& P, const ReferenceSpread& s,
                    const std::string& which) {
  const double size = 1.0 + P.cwiseAbs().maxCoeff();
  if (!(s.rms > 1e-12 * size)) {
    fail("rotation undetermined: the " + which + " references coincide (spread " +
         std::to_string(s.rms) + ")");
  }
}

// --- Ceres functors -------------------------------------------------------

template <class T>
void stretch_matrix(const T* g, T S[4]) {
  using std::cosh;
  using std::exp;
  using std::sinh;
  using std::sqrt;
  const T r2 = g[1] * g[1] + g[2] * g[2];
  T ch, sh;  // cosh r, sinh(r)/r
  if (r2 < T(1e-8)) {
    ch = T(1) + r2 / T(2) + r2 * r2 / T(24);
    sh = T(1) + r2 / T(6) + r2 * r2 / T(120);
  } else {
    const T r = sqrt(r2);
    ch = cosh(r);
    sh = sinh(r) / r;
  }
  const T e = exp(g[0]);
  S[0] = e * (ch + sh * g[1]);
  S[1] = e * sh * g[2];
  S[2] = S[1];
  S[3] = e * (ch - sh * g[1]);
}

/// f(a) = R(θ) S(g) a + t − c.
struct LinearRef {
  double ax, ay, cx, cy;
  template <class T>
  bool operator()(const T* th, const T* t, const T* g, T* r) const {
    using std::cos;
    using std::sin;
    T S[4];
    stretch_matrix(g, S);
    const T sx = S[0] * ax + S[1] * ay, sy = S[2] * ax + S[3] * ay;
    const T c = cos(th[0]), s = sin(th[0]);
    r[0] = c * sx - s * sy + t[0] - cx;
    r[1] = s * sx + c * sy + t[1] - cy;
    return true;
  }
};

/// f(a) = R(θ) (a + Σ β_q d_q) + t − c over one grid cell.
struct WarpRef {
  double ax, ay, cx, cy, b0, b1, b2, b3;
  template <class T>
  bool operator()(const T* th, const T* t, const T* d0, const T* d1, const T* d2, const T* d3,
                  T* r) const {
    using std::cos;
    using std::sin;
    const T x = ax + b0 * d0[0] + b1 * d1[0] + b2 * d2[0] + b3 * d3[0];
    const T y = ay + b0 * d0[1] + b1 * d1[1] + b2 * d2[1] + b3 * d3[1];
    const T c = cos(th[0]), s = sin(th[0]);
    r[0] = c * x - s * y + t[0] - cx;
    r[1] = s * x + c * y + t[1] - cy;
    return true;
  }
};

struct StretchPenalty {
  double k;
  template <class T>
  bool operator()(const T* g, T* r) const {
    r[0] = k * g[0];
    r[1] = k * g[1];
    r[2] = k * g[2];
    return true;
  }
};

struct EdgePenalty {
  double k;
  template <class T>
  bool operator()(const T* a, const T* b, T* r) const {
    r[0] = k * (a[0] - b[0]);
    r[1] = k * (a[1] - b[1]);
    return true;
  }
};

/// Cell and bilinear weights of x in the grid of `tr`.
void grid_locate(const Transform2& tr, const Eigen::Vector2d& x, int& i, int& j, double& fx,
                 double& fy) {
  const int n = tr.warp_cells;
  const Eigen::Vector2d lo = tr.warp_box.min(), size = tr.warp_box.sizes();
  const Eigen::Vector2d q = x.cwiseMax(lo).cwiseMin(tr.warp_box.max());
  const double sx = (q.x() - lo.x()) / size.x() * n, sy = (q.y() - lo.y()) / size.y() * n;
  i = std::clamp(static_cast<int>(std::floor(sx)), 0, n - 1);
  j = std::clamp(static_cast<int>(std::floor(sy)), 0, n - 1);
  fx = sx - i;
  fy = sy - j;
}

}  // namespace

// --- Transform2 -------------------------------------------------------------

Eigen::Vector2d Transform2::displacement(const Eigen::Vector2d& x) const {
  if (!has_warp()) return Eigen::Vector2d::Zero();
  int i, j;
  double fx, fy;
  grid_locate(*this, x, i, j, fx, fy);
  const int s = warp_cells + 1;
  auto node = [&](int a, int b) -> Eigen::Vector2d {
    return warp_nodes.row(b * s + a).transpose();
  };
  return (1 - fx) * (1 - fy) * node(i, j) + fx * (1 - fy) * node(i + 1, j) +
         (1 - fx) * fy * node(i, j + 1) + fx * fy * node(i + 1, j + 1);
}

Eigen::Vector2d Transform2::apply(const Eigen::Vector2d& x) const {
  return linear * (x + displacement(x)) + translation;
}

MatX2 Transform2::apply_rows(const Eigen::Ref<const MatX2>& P) const {
  MatX2 out(P.rows(), 2);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    out.row(i) = apply(Eigen::Vector2d(P.row(i).transpose())).transpose();
  }
  return out;
}

// --- free functions ---------------------------------------------------------

std::string to_string(AlignModel model) {
  switch (model) {
    case AlignModel::rigid: return "rigid";
    case AlignModel::scale: return "scale";
    case AlignModel::stretch: return "stretch";
    case AlignModel::warp: return "warp";
  }
  return "unknown";
}

std::string to_string(AlignLoss loss) {
  switch (loss) {
    case AlignLoss::squared: return "squared";
    case AlignLoss::huber: return "huber";
    case AlignLoss::cauchy: return "cauchy";
  }
  return "unknown";
}

ReferenceSpread reference_spread(const Eigen::Ref<const MatX2>& source,
                                 const Eigen::VectorXd& weights) {
  const Eigen::VectorXd w = check_inputs(source, nullptr, weights);
  return spread_of(source, w);
}

ProcrustesResult procrustes_2d(const Eigen::Ref<const MatX2>& source,
                               const Eigen::Ref<const MatX2>& target,
                               const Eigen::VectorXd& weights) {
  const Eigen::VectorXd w = check_inputs(source, &target, weights);
  ProcrustesResult res;
  res.spread = spread_of(source, w);
  require_spread(source, res.spread, "source");
  const ReferenceSpread ts = spread_of(target, w);
  require_spread(target, ts, "target");
  double sdot = 0.0, scross = 0.0;
  for (Eigen::Index i = 0; i < source.rows(); ++i) {
    const Eigen::Vector2d a = source.row(i).transpose() - res.spread.centroid;
    const Eigen::Vector2d c = target.row(i).transpose() - ts.centroid;
    sdot += w[i] * a.dot(c);
    scross += w[i] * (a.x() * c.y() - a.y() * c.x());
  }
  if (!(std::hypot(sdot, scross) > 1e-14 * w.sum() * res.spread.rms * ts.rms)) {
    fail("rotation undetermined: the references' cross-covariance has no rotational part");
  }
  res.angle = std::atan2(scross, sdot);
  res.transform.linear = rotation(res.angle);
  res.transform.translation = ts.centroid - res.transform.linear * res.spread.centroid;
  double sum = 0.0;
  for (Eigen::Index i = 0; i < source.rows(); ++i) {
    const double r =
        (res.transform.apply(Eigen::Vector2d(source.row(i).transpose())) - target.row(i).transpose())
            .norm();
    sum += w[i] * r * r;
    res.max_residual = std::max(res.max_residual, r);
  }
  res.rms = std::sqrt(sum / w.sum());
  return res;
}

AlignResult align_2d(const Eigen::Ref<const MatX2>& source, const Eigen::Ref<const MatX2>& target,
                     const Eigen::VectorXd& weights, const AlignOptions& options) {
  const Timer t0;
  if (!std::isfinite(options.stretch_weight) || options.stretch_weight < 0.0)
    fail("stretch_weight must be finite and >= 0");
  if (options.loss != AlignLoss::squared &&
      (!std::isfinite(options.loss_scale) || !(options.loss_scale > 0.0)))
    fail("loss_scale must be finite and > 0");
  if (options.warp_cells < 1 || options.warp_cells > 64) fail("warp_cells must be in [1, 64]");
  if (!(options.collinear_tolerance >= 0.0 && options.collinear_tolerance < 1.0))
    fail("collinear_tolerance must be in [0, 1)");
  if (options.max_iterations < 1) fail("max_iterations must be >= 1");
  const Eigen::VectorXd w = check_inputs(source, &target, weights);
  const ProcrustesResult pr = procrustes_2d(source, target, w);  // also checks spreads
  AlignResult res;
  res.spread = pr.spread;
  const AlignModel model = options.model;
  if ((model == AlignModel::stretch || model == AlignModel::warp) &&
      res.spread.aspect < options.collinear_tolerance) {
    fail("the source references are (nearly) collinear (aspect " +
         std::to_string(res.spread.aspect) + " < collinear_tolerance " +
         std::to_string(options.collinear_tolerance) + "): the " + to_string(model) +
         " across their line is undetermined");
  }
  const double W = w.sum(), ell = res.spread.rms;
  const double penalty = options.stretch_weight * W * ell * ell;

  double theta = options.init_from_procrustes ? pr.angle : 0.0;
  double t[2] = {0.0, 0.0};
  if (options.init_from_procrustes) {
    t[0] = pr.transform.translation.x();
    t[1] = pr.transform.translation.y();
  }
  double g[3] = {0.0, 0.0, 0.0};
  Transform2 tr;
  std::vector<double> nodes;

  ceres::Problem problem;
  auto loss_for = [&](double wi) -> ceres::LossFunction* {
    ceres::LossFunction* rho = nullptr;
    const double a = options.loss_scale * ell;
    if (options.loss == AlignLoss::huber) rho = new ceres::HuberLoss(a);
    if (options.loss == AlignLoss::cauchy) rho = new ceres::CauchyLoss(a);
    return new ceres::ScaledLoss(rho, wi, ceres::TAKE_OWNERSHIP);
  };
  problem.AddParameterBlock(&theta, 1);
  problem.AddParameterBlock(t, 2);
  if (model != AlignModel::warp) {
    for (Eigen::Index i = 0; i < source.rows(); ++i) {
      if (w[i] == 0.0) continue;
      auto* cost = new ceres::AutoDiffCostFunction<LinearRef, 2, 1, 2, 3>(
          new LinearRef{source(i, 0), source(i, 1), target(i, 0), target(i, 1)});
      problem.AddResidualBlock(cost, loss_for(w[i]), &theta, t, g);
    }
    if (model == AlignModel::rigid) {
      problem.SetParameterBlockConstant(g);
    } else {
      if (model == AlignModel::scale) {
        problem.SetManifold(g, new ceres::SubsetManifold(3, {1, 2}));
      }
      if (penalty > 0.0) {
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<StretchPenalty, 3, 3>(
                                     new StretchPenalty{std::sqrt(2.0 * penalty)}),
                                 nullptr, g);
      }
    }
  } else {
    Eigen::AlignedBox2d box = options.warp_box;
    if (box.isEmpty()) {
      box = Eigen::AlignedBox2d();
      for (Eigen::Index i = 0; i < source.rows(); ++i) box.extend(Eigen::Vector2d(source.row(i).transpose()));
    }
    if (!(box.sizes().minCoeff() > 0.0)) fail("warp_box has zero width or height");
    for (Eigen::Index i = 0; i < source.rows(); ++i) {
      if (!box.contains(Eigen::Vector2d(source.row(i).transpose()))) {
        fail("warp_box must contain every source reference (reference " + std::to_string(i) +
             " is outside)");
      }
    }
    const int n = options.warp_cells, s = n + 1;
    tr.warp_box = box;
    tr.warp_cells = n;
    nodes.assign(static_cast<std::size_t>(2 * s * s), 0.0);
    for (int q = 0; q < s * s; ++q) problem.AddParameterBlock(&nodes[2 * q], 2);
    problem.SetParameterBlockConstant(&nodes[0]);  // gauge: constant d = translation
    for (Eigen::Index i = 0; i < source.rows(); ++i) {
      if (w[i] == 0.0) continue;
      int ci, cj;
      double fx, fy;
      grid_locate(tr, Eigen::Vector2d(source.row(i).transpose()), ci, cj, fx, fy);
      auto* f = new WarpRef{source(i, 0),        source(i, 1),         target(i, 0),
                            target(i, 1),        (1 - fx) * (1 - fy),  fx * (1 - fy),
                            (1 - fx) * fy,       fx * fy};
      auto* cost = new ceres::AutoDiffCostFunction<WarpRef, 2, 1, 2, 2, 2, 2, 2>(f);
      problem.AddResidualBlock(cost, loss_for(w[i]), &theta, t, &nodes[2 * (cj * s + ci)],
                               &nodes[2 * (cj * s + ci + 1)], &nodes[2 * ((cj + 1) * s + ci)],
                               &nodes[2 * ((cj + 1) * s + ci + 1)]);
    }
    if (penalty > 0.0) {
      const double ne = 2.0 * n * s;
      const double hx = box.sizes().x() / n, hy = box.sizes().y() / n;
      for (int b = 0; b < s; ++b) {
        for (int a = 0; a < s; ++a) {
          if (a + 1 < s) {
            problem.AddResidualBlock(new ceres::AutoDiffCostFunction<EdgePenalty, 2, 2, 2>(
                                         new EdgePenalty{std::sqrt(penalty / ne) / hx}),
                                     nullptr, &nodes[2 * (b * s + a)], &nodes[2 * (b * s + a + 1)]);
          }
          if (b + 1 < s) {
            problem.AddResidualBlock(new ceres::AutoDiffCostFunction<EdgePenalty, 2, 2, 2>(
                                         new EdgePenalty{std::sqrt(penalty / ne) / hy}),
                                     nullptr, &nodes[2 * (b * s + a)], &nodes[2 * ((b + 1) * s + a)]);
          }
        }
      }
    }
  }

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-15;
  so.gradient_tolerance = 1e-15;
  so.parameter_tolerance = 1e-15;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  res.angle = std::remainder(theta, 2.0 * std::numbers::pi);
  const Eigen::Matrix2d R = rotation(theta);
  double S[4];
  stretch_matrix(g, S);
  res.stretch << S[0], S[1], S[2], S[3];
  res.scale = std::sqrt(res.stretch.determinant());
  tr.linear = R * res.stretch;
  tr.translation << t[0], t[1];
  if (tr.has_warp()) {
    tr.warp_nodes = Eigen::Map<const MatX2>(nodes.data(), static_cast<Eigen::Index>(nodes.size() / 2), 2);
  }
  res.transform = tr;
  res.residuals.resize(source.rows());
  double sum = 0.0;
  for (Eigen::Index i = 0; i < source.rows(); ++i) {
    const double r =
        (tr.apply(Eigen::Vector2d(source.row(i).transpose())) - target.row(i).transpose()).norm();
    res.residuals[i] = r;
    sum += w[i] * r * r;
    res.max_residual = std::max(res.max_residual, r);
  }
  res.rms = std::sqrt(sum / W);
  res.initial_cost = summary.initial_cost;
  res.final_cost = summary.final_cost;
  res.iterations = static_cast<int>(summary.iterations.size()) - 1;
  res.converged = summary.termination_type == ceres::CONVERGENCE;
  res.message = summary.message;
  if (!summary.IsSolutionUsable()) fail("Ceres failed: " + summary.message);
  res.seconds = t0.seconds();
  return res;
}

}  // namespace blend::solvers
