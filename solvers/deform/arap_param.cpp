#include "solvers/deform/arap_param.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include "solvers/common/parallel.h"
#include "solvers/deform/anderson.h"
#include "solvers/deform/detail_arap_param.h"

namespace blend::solvers {

namespace arap_param_detail {

void fail(const std::string& what) { throw SolverError("arap_param: " + what); }

}  // namespace arap_param_detail

namespace {

using arap_param_detail::cross2;
using arap_param_detail::fail;

/// Isometric 2-D frame of a 3-D triangle: p0 = (0,0), p1 = (l1, 0),
/// p2 = (x2, y2) with y2 > 0; area and barycentric gradients g (g0x, g0y,
/// g1x, g1y, g2x, g2y) in that frame.
struct Frame {
  double area = 0.0;
  double l1 = 0.0, x2 = 0.0, y2 = 0.0;
  double g[6] = {0, 0, 0, 0, 0, 0};
};

/// Returns false for a degenerate (or non-finite) triangle.
bool make_frame(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                Frame& fr) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const double l1 = e1.norm();
  const double cr = e1.cross(e2).norm();
  const double longest2 = std::max({e1.squaredNorm(), e2.squaredNorm(), (c - b).squaredNorm()});
  if (!(l1 > 0.0) || !(cr > 1e-14 * longest2) || !std::isfinite(cr)) return false;
  fr.l1 = l1;
  fr.x2 = e1.dot(e2) / l1;
  fr.y2 = cr / l1;
  fr.area = 0.5 * cr;
  const double inv = 1.0 / cr;  // 1 / (2A)
  fr.g[0] = -fr.y2 * inv;
  fr.g[1] = (fr.x2 - l1) * inv;
  fr.g[2] = fr.y2 * inv;
  fr.g[3] = -fr.x2 * inv;
  fr.g[4] = 0.0;
  fr.g[5] = l1 * inv;
  return true;
}

struct Topology {
  std::vector<int> boundary;  // the single loop, surface on the left
  int edges = 0;
};

/// Validates F against n vertices and extracts the single boundary loop.
Topology check_disk(Eigen::Index n, const Eigen::Ref<const MatX3int>& F) {
  const Eigen::Index m = F.rows();
  if (m < 1) fail("no triangles");
  std::vector<int> used(static_cast<std::size_t>(n), 0);
  for (Eigen::Index t = 0; t < m; ++t) {
    for (int k = 0; k < 3; ++k) {
      const int v = F(t, k);
      if (v < 0 || v >= n) {
        fail("triangle " + std::to_string(t) + " has vertex index " + std::to_string(v) +
             " out of range [0, " + std::to_string(n) + ")");
      }
      used[static_cast<std::size_t>(v)] = 1;
    }
    if (F(t, 0) == F(t, 1) || F(t, 1) == F(t, 2) || F(t, 0) == F(t, 2)) {
      fail("triangle " + std::to_string(t) + " repeats a vertex");
    }
  }
  for (Eigen::Index v = 0; v < n; ++v) {
    if (!used[static_cast<std::size_t>(v)]) {
      fail("vertex " + std::to_string(v) + " is used by no triangle (isolated)");
    }
  }
  // Outgoing half-edges per vertex (counting sort by source).
  std::vector<int> ptr(static_cast<std::size_t>(n) + 1, 0), dst(static_cast<std::size_t>(3 * m));
  for (Eigen::Index t = 0; t < m; ++t)
    for (int k = 0; k < 3; ++k) ++ptr[static_cast<std::size_t>(F(t, k)) + 1];
  for (Eigen::Index v = 0; v < n; ++v) ptr[v + 1] += ptr[v];
  std::vector<int> fill(ptr.begin(), ptr.end() - 1);
  for (Eigen::Index t = 0; t < m; ++t)
    for (int k = 0; k < 3; ++k) dst[fill[F(t, k)]++] = F(t, (k + 1) % 3);
  for (Eigen::Index v = 0; v < n; ++v) {
    std::sort(dst.begin() + ptr[v], dst.begin() + ptr[v + 1]);
    for (int p = ptr[v] + 1; p < ptr[v + 1]; ++p) {
      if (dst[p] == dst[p - 1]) {
        fail("edge (" + std::to_string(v) + ", " + std::to_string(dst[p]) +
             ") is traversed twice in the same direction (inconsistent orientation or "
             "non-manifold edge)");
      }
    }
  }
  auto has_edge = [&](int i, int j) {
    return std::binary_search(dst.begin() + ptr[i], dst.begin() + ptr[i + 1], j);
  };
  // Boundary half-edges i→j: (j, i) missing. next[i] = j.
  std::vector<int> next(static_cast<std::size_t>(n), -1);
  int nb = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int p = ptr[i]; p < ptr[i + 1]; ++p) {
      const int j = dst[p];
      if (has_edge(j, static_cast<int>(i))) continue;
      if (next[i] != -1) {
        fail("boundary vertex " + std::to_string(i) +
             " is non-manifold (two boundary edges leave it)");
      }
      next[i] = j;
      ++nb;
    }
  }
  Topology topo;
  topo.edges = (3 * static_cast<int>(m) + nb) / 2;
  const long long chi = static_cast<long long>(n) - topo.edges + m;
  int loops = 0;
  std::vector<char> seen(static_cast<std::size_t>(n), 0);
  for (Eigen::Index s = 0; s < n; ++s) {
    if (next[s] == -1 || seen[s]) continue;
    ++loops;
    std::vector<int> loop;
    int v = static_cast<int>(s);
    while (!seen[v]) {
      seen[v] = 1;
      loop.push_back(v);
      v = next[v];
      if (v == -1) fail("open boundary chain (non-manifold boundary)");
    }
    if (loops == 1) topo.boundary = std::move(loop);
  }
  if (loops != 1 || chi != 1) {
    fail("the mesh is not a topological disk (" + std::to_string(loops) +
         " boundary loops, Euler characteristic " + std::to_string(chi) +
         "; a disk has 1 and 1)");
  }
  return topo;
}

}  // namespace

std::string to_string(ArapInit init) {
  switch (init) {
    case ArapInit::tutte: return "tutte";
    case ArapInit::harmonic: return "harmonic";
    case ArapInit::lscm: return "lscm";
    case ArapInit::plane: return "plane";
  }
  return "unknown";
}

std::string to_string(ParamEnergy energy) {
  switch (energy) {
    case ParamEnergy::arap: return "arap";
    case ParamEnergy::symmetric_dirichlet: return "symmetric_dirichlet";
    case ParamEnergy::arap_barrier: return "arap_barrier";
  }
  return "unknown";
}

std::string to_string(ArapStop stop) {
  switch (stop) {
    case ArapStop::relative_change: return "relative_change";
    case ArapStop::energy_tolerance: return "energy_tolerance";
    case ArapStop::max_iterations: return "max_iterations";
    case ArapStop::stalled: return "stalled";
    case ArapStop::blocked: return "blocked";
  }
  return "unknown";
}

Eigen::VectorXd signed_uv_areas(const Eigen::Ref<const MatX3int>& F,
                                const Eigen::Ref<const MatX2>& uv) {
  Eigen::VectorXd a(F.rows());
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    const int i = F(t, 0), j = F(t, 1), k = F(t, 2);
    if (std::min({i, j, k}) < 0 || std::max({i, j, k}) >= uv.rows()) {
      fail("signed_uv_areas: triangle " + std::to_string(t) + " has an index out of range");
    }
    a[t] = 0.5 * cross2(uv(j, 0) - uv(i, 0), uv(j, 1) - uv(i, 1), uv(k, 0) - uv(i, 0),
                        uv(k, 1) - uv(i, 1));
  }
  return a;
}

ArapParameterizer::ArapParameterizer() = default;
ArapParameterizer::~ArapParameterizer() = default;
ArapParameterizer::ArapParameterizer(ArapParameterizer&&) noexcept = default;
ArapParameterizer& ArapParameterizer::operator=(ArapParameterizer&&) noexcept = default;

bool ArapParameterizer::ready() const { return impl_ && impl_->solver != nullptr; }

const ArapParamOptions& ArapParameterizer::options() const {
  if (!impl_) fail("options() before precompute()");
  return impl_->opt;
}

const std::vector<int>& ArapParameterizer::boundary() const {
  if (!impl_) fail("boundary() before precompute()");
  return impl_->boundary;
}

void check_options(const ArapParamOptions& options) {
  if (options.max_iterations < 0) fail("max_iterations must be >= 0");
  if (!(options.relative_tolerance >= 0.0) || !std::isfinite(options.relative_tolerance))
    fail("relative_tolerance must be finite and >= 0");
  if (!(options.energy_tolerance >= 0.0) || !std::isfinite(options.energy_tolerance))
    fail("energy_tolerance must be finite and >= 0");
  if (!(options.step_fraction > 0.0 && options.step_fraction < 1.0))
    fail("step_fraction must be in (0, 1)");
  if (options.threads < 0) fail("threads must be >= 0 (0: hardware concurrency)");
  if (options.anderson < 0 || options.anderson > 50) fail("anderson must be in [0, 50]");
  if (!(options.barrier_weight > 0.0) || !std::isfinite(options.barrier_weight))
    fail("barrier_weight must be finite and > 0");
  if (!(options.barrier_area > 0.0 && options.barrier_area < 1.0))
    fail("barrier_area must be in (0, 1)");
  if (!has_linear_solver(options.backend))
    make_linear_solver(options.backend);  // throws, listing the known names
}

const SpMat& ArapParameterizer::Impl::stiffness() const {
  if (has_stiffness) return K;
  // K_ab = Σ_t A_t ∇φ_a · ∇φ_b over the triangles t of a and b.
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(9 * m));
  for (Eigen::Index t = 0; t < m; ++t) {
    const double* g = &grad[6 * t];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        trip.emplace_back(F(t, a), F(t, b), area[t] * (g[2 * a] * g[2 * b] + g[2 * a + 1] * g[2 * b + 1]));
  }
  K.resize(n, n);
  K.setFromTriplets(trip.begin(), trip.end());
  pin_col.clear();
  for (SpMat::InnerIterator it(K, 0); it; ++it) {
    if (it.row() > 0) pin_col.emplace_back(static_cast<int>(it.row()), it.value());
  }
  has_stiffness = true;
  return K;
}

void ArapParameterizer::Impl::factor_global() {
  const SpMat Kff = stiffness().bottomRightCorner(n - 1, n - 1);
  try {
    solver->compute(Kff);
  } catch (const SolverError& e) {
    fail(std::string("global system factorization failed: ") + e.what());
  }
  factored = true;
}

void ArapParameterizer::precompute(const Eigen::Ref<const MatX3d>& V,
                                   const Eigen::Ref<const MatX3int>& F,
                                   const ArapParamOptions& options) {
  const Timer t0;
  impl_.reset();
  check_options(options);
  if (!V.allFinite()) fail("vertex positions are not finite");
  const Eigen::Index n = V.rows(), m = F.rows();
  if (n < 3) fail("fewer than 3 vertices");
  const Topology topo = check_disk(n, F);

  auto im = std::make_unique<Impl>();
  im->opt = options;
  im->threads = resolve_threads(options.threads);
  im->n = n;
  im->m = m;
  im->F = F;
  im->V3 = V;
  im->boundary = topo.boundary;
  im->boundary_len.resize(im->boundary.size());
  for (std::size_t k = 0; k < im->boundary.size(); ++k) {
    const int i = im->boundary[k], j = im->boundary[(k + 1) % im->boundary.size()];
    im->boundary_len[k] = (V.row(j) - V.row(i)).norm();
  }

  // Frames and gradients.
  im->area.resize(static_cast<std::size_t>(m));
  im->grad.resize(static_cast<std::size_t>(6 * m));
  for (Eigen::Index t = 0; t < m; ++t) {
    const int v[3] = {F(t, 0), F(t, 1), F(t, 2)};
    Frame fr;
    if (!make_frame(V.row(v[0]).transpose(), V.row(v[1]).transpose(), V.row(v[2]).transpose(),
                    fr)) {
      fail("triangle " + std::to_string(t) + " (" + std::to_string(v[0]) + ", " +
           std::to_string(v[1]) + ", " + std::to_string(v[2]) + ") is degenerate (zero area)");
    }
    im->area[t] = fr.area;
    im->total_area += fr.area;
    std::copy(fr.g, fr.g + 6, &im->grad[6 * t]);
  }

  // Corner incidences by vertex, in triangle order.
  im->inc_ptr.assign(static_cast<std::size_t>(n) + 1, 0);
  for (Eigen::Index t = 0; t < m; ++t)
    for (int k = 0; k < 3; ++k) ++im->inc_ptr[static_cast<std::size_t>(F(t, k)) + 1];
  for (Eigen::Index v = 0; v < n; ++v) im->inc_ptr[v + 1] += im->inc_ptr[v];
  im->inc_tri.resize(static_cast<std::size_t>(3 * m));
  im->incw.resize(static_cast<std::size_t>(6 * m));
  {
    std::vector<int> fill(im->inc_ptr.begin(), im->inc_ptr.end() - 1);
    for (Eigen::Index t = 0; t < m; ++t) {
      for (int k = 0; k < 3; ++k) {
        const int p = fill[F(t, k)]++;
        im->inc_tri[p] = static_cast<int>(t);
        im->incw[2 * p] = im->area[t] * im->grad[6 * t + 2 * k];
        im->incw[2 * p + 1] = im->area[t] * im->grad[6 * t + 2 * k + 1];
      }
    }
  }

  // Every start but the plane projection needs the stiffness.
  if (options.init != ArapInit::plane) im->stiffness();
  // The initial map needs its own factorization (all but the plane start):
  // run it alongside the global system's when a second thread is allowed.
  // Same computation either way, so the result does not depend on threads.
  if (im->threads >= 2 && options.init != ArapInit::plane) {
    const Impl* self = im.get();
    im->pending_init = std::async(std::launch::async, [self] { return self->initial_map(); });
  }

  // Pinned global system: vertex 0 fixed. The projection needs no
  // factorization, and a nearly developable mesh starts within
  // energy_tolerance: with it, solve() factors on its first global step.
  LinearSolverOptions lo = options.solver_options;
  lo.many_solves = true;  // one factor, a 2-column solve per iteration
  if (lo.num_threads == 0) lo.num_threads = options.threads;
  im->solver = make_linear_solver(options.backend, lo);
  if (options.init != ArapInit::plane) im->factor_global();

  im->rot.assign(static_cast<std::size_t>(2 * m), 0.0);
  im->positive.assign(static_cast<std::size_t>(m), 0);
  im->positive_new.assign(static_cast<std::size_t>(m), 0);
  im->block_energy.assign(static_cast<std::size_t>(im->tri_blocks()), 0.0);
  im->block_step.assign(static_cast<std::size_t>(im->tri_blocks()), 0.0);
  im->block_bad.assign(static_cast<std::size_t>(im->tri_blocks()), 0);
  im->rhs.resize(n - 1, 2);
  im->u_prev.resize(n, 2);
  im->u_glob.resize(n, 2);
  if (options.energy == ParamEnergy::arap_barrier) {
    im->barrier = true;
    im->bmat.assign(static_cast<std::size_t>(4 * m), 0.0);
  }
  if (options.energy == ParamEnergy::symmetric_dirichlet) {
    im->sd = true;
    im->build_sd_pattern();
    im->sd_solver = make_linear_solver(options.backend, options.solver_options);
    im->sd_solver->analyze(im->H);
  }
  im->precompute_seconds = t0.seconds();
  impl_ = std::move(im);
}

MatX2 ArapParameterizer::initialize() {
  if (!ready()) fail("initialize() before a successful precompute()");
  Impl& im = *impl_;
  // The start precompute() began on a second thread, else computed here;
  // init_seconds is the computation's own time either way.
  Impl::InitialMap init = im.pending_init.valid() ? im.pending_init.get() : im.initial_map();
  im.init_flipped = init.flipped;
  im.init_used = init.used;
  im.init_seconds = init.seconds;
  im.initialized = true;
  return std::move(init.uv);
}

ArapParamReport ArapParameterizer::solve(MatX2& uv) {
  if (!ready()) fail("solve() before a successful precompute()");
  Impl& im = *impl_;
  if (uv.rows() != im.n || uv.cols() != 2) {
    fail("uv is " + std::to_string(uv.rows()) + "x" + std::to_string(uv.cols()) + ", expected " +
         std::to_string(im.n) + "x2");
  }
  if (!uv.allFinite()) fail("uv has non-finite entries");
  ArapParamReport rep;
  rep.init_requested = im.opt.init;
  rep.init_used = im.initialized ? im.init_used : im.opt.init;
  rep.init_flipped = im.init_flipped;
  rep.init_seconds = im.init_seconds;
  rep.precompute_seconds = im.precompute_seconds;

  const Timer t_start;
  // Every triangle must start positive.
  std::fill(im.positive.begin(), im.positive.end(), 1);
  int bad = 0;
  Timer tl;
  double E = im.local(uv, bad);
  rep.local_seconds += tl.seconds();
  if (bad > 0) {
    fail("the initial map has " + std::to_string(bad) +
         " flipped or degenerate triangles (signed UV area <= 0); the flip-free iterations "
         "need an injective start");
  }
  rep.initial_energy = E;
  if (im.opt.record_history) {
    rep.energy_history.reserve(static_cast<std::size_t>(im.opt.max_iterations) + 1);
    rep.energy_history.push_back(E);
  }
  if (E <= im.opt.energy_tolerance) {
    rep.converged = true;
    rep.stop = ArapStop::energy_tolerance;
  }
  if (!rep.converged && im.opt.max_iterations > 0 && !im.factored) {
    const Timer tf;
    im.factor_global();
    im.precompute_seconds += tf.seconds();
    rep.precompute_seconds = im.precompute_seconds;
  }
  constexpr int kBlockedIterations = 5;
  int blocked_in_a_row = 0;
  // Anderson acceleration on the flattened (row-major) UV array.
  std::unique_ptr<AndersonAccelerator> anderson;
  constexpr int kMaxRefusedInARow = 3;
  int refused_in_a_row = 0;
  if (im.opt.anderson > 0 && !im.sd && im.opt.line_search && im.n > 0)
    anderson = std::make_unique<AndersonAccelerator>(2 * im.n, im.opt.anderson,
                                                     std::max(1, im.threads));
  // ARAP + barrier: directional derivative of the objective along the
  // current direction u_glob − u_prev (Armijo's condition).
  double slope = 0.0;
  constexpr double kArmijo = 1e-4;
  // The plain step: along u_glob − u_prev, the flip-free fraction of the
  // largest injective step, halved until no triangle flips (and, for SD,
  // the energy does not rise; for ARAP + barrier, Armijo's condition
  // holds). Sets tau (0: stalled, uv back at u_prev); returns the energy at
  // the new uv.
  auto line_search_step = [&](double& tau) {
    Timer ts;
    const double tmax = im.opt.line_search ? im.max_step() : 2.0 / im.opt.step_fraction;
    tau = std::min(tmax > 1.0 / im.opt.step_fraction ? 1.0 : im.opt.step_fraction * tmax, 1.0);
    rep.line_search_seconds += ts.seconds();
    for (int halvings = 0;; ++halvings) {
      ts.restart();
      im.blend_into(uv, tau);
      rep.line_search_seconds += ts.seconds();
      tl.restart();
      const double E_new = im.local(uv, bad);
      rep.local_seconds += tl.seconds();
      // SD: also require that the energy does not increase (the ARAP step
      // cannot increase it, see the header).
      const bool decreases = im.sd         ? E_new <= E
                             : im.barrier ? E_new <= E + kArmijo * tau * slope
                                          : true;
      if ((bad == 0 && decreases) || !im.opt.line_search) return E_new;
      if (halvings >= 60) {  // give up: stay where we were
        tau = 0.0;
        uv = im.u_prev;
        return im.local(uv, bad);
      }
      tau *= 0.5;
    }
  };
  for (int it = 0; it < im.opt.max_iterations && !rep.converged; ++it) {
    im.u_prev = uv;
    Timer tg;
    if (im.sd) {
      im.global_step_sd(uv, rep.last_solve);
    } else if (im.barrier) {
      slope = im.global_step_barrier(uv, rep.last_solve);
    } else {
      im.global_step(uv, rep.last_solve);
    }
    rep.global_seconds += tg.seconds();

    double E_new = E;
    double tau = 1.0;
    bool extrapolated = false;
    if (anderson) {
      Timer ta;
      const Eigen::Map<const Eigen::VectorXd> x(im.u_prev.data(), 2 * im.n);
      const Eigen::Map<const Eigen::VectorXd> g(im.u_glob.data(), 2 * im.n);
      const Eigen::VectorXd& proposal = anderson->step(x, g);
      rep.line_search_seconds += ta.seconds();
      if (anderson->history_used() > 0) {
        Eigen::Map<Eigen::VectorXd>(uv.data(), 2 * im.n) = proposal;
        tl.restart();
        E_new = im.local(uv, bad);
        rep.local_seconds += tl.seconds();
        extrapolated = bad == 0 && E_new < E;
        if (extrapolated) {
          ++rep.anderson_accepted;
          refused_in_a_row = 0;
        } else {
          ++rep.anderson_rejected;
          // Against the flip barrier the extrapolation keeps failing; stop
          // paying for it.
          if (++refused_in_a_row >= kMaxRefusedInARow) anderson.reset();
        }
      }
    }
    if (!extrapolated) E_new = line_search_step(tau);
    if (tau < 1.0) ++rep.limited_steps;
    rep.min_step = std::min(rep.min_step, tau);
    std::swap(im.positive, im.positive_new);
    ++rep.iterations;
    if (im.opt.record_history) rep.energy_history.push_back(E_new);
    rep.relative_change = E > 0.0 ? (E - E_new) / E : 0.0;
    const double E_prev = E;
    E = E_new;
    if (tau == 0.0) {
      rep.stop = ArapStop::stalled;
      break;
    }
    if (E <= im.opt.energy_tolerance) {
      rep.converged = true;
      rep.stop = ArapStop::energy_tolerance;
    } else if (E_prev - E <= im.opt.relative_tolerance * E_prev) {
      // Small progress only means convergence when the full step was taken;
      // under a limiting line search it means the flip barrier blocks.
      if (tau == 1.0 || im.sd || im.barrier) {
        rep.converged = true;
        rep.stop = ArapStop::relative_change;
      } else if (++blocked_in_a_row >= kBlockedIterations) {
        rep.stop = ArapStop::blocked;
        break;
      }
    } else {
      blocked_in_a_row = 0;
    }
  }
  if (!rep.converged && rep.stop != ArapStop::stalled && rep.stop != ArapStop::blocked) {
    rep.stop = ArapStop::max_iterations;
  }
  rep.energy = E;
  rep.arap_energy = im.sd || im.barrier ? im.arap_energy(uv) : E;
  rep.flipped = im.count_flipped(uv);
  rep.solve_seconds = t_start.seconds();
  return rep;
}

ArapParamResult arap_parameterize(const Eigen::Ref<const MatX3d>& V,
                                  const Eigen::Ref<const MatX3int>& F,
                                  const ArapParamOptions& options) {
  ArapParameterizer p;
  p.precompute(V, F, options);
  ArapParamResult r;
  r.uv = p.initialize();
  r.report = p.solve(r.uv);
  return r;
}

UvDistortion uv_distortion(const Eigen::Ref<const MatX3d>& V, const Eigen::Ref<const MatX3int>& F,
                           const Eigen::Ref<const MatX2>& uv) {
  if (uv.rows() != V.rows()) {
    fail("uv_distortion: uv has " + std::to_string(uv.rows()) + " rows, V has " +
         std::to_string(V.rows()));
  }
  UvDistortion d;
  d.triangles = static_cast<int>(F.rows());
  double wsum = 0.0, area3 = 0.0, areauv = 0.0, angle_sum = 0.0;
  long long corners = 0;
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    const int v[3] = {F(t, 0), F(t, 1), F(t, 2)};
    for (int k = 0; k < 3; ++k) {
      if (v[k] < 0 || v[k] >= V.rows()) {
        fail("uv_distortion: triangle " + std::to_string(t) + " has an index out of range");
      }
    }
    Frame fr;
    if (!make_frame(V.row(v[0]).transpose(), V.row(v[1]).transpose(), V.row(v[2]).transpose(),
                    fr)) {
      fail("uv_distortion: triangle " + std::to_string(t) + " is degenerate");
    }
    area3 += fr.area;
    const double* g = fr.g;
    double a = 0, b = 0, c = 0, e = 0;
    for (int k = 0; k < 3; ++k) {
      a += uv(v[k], 0) * g[2 * k];
      b += uv(v[k], 0) * g[2 * k + 1];
      c += uv(v[k], 1) * g[2 * k];
      e += uv(v[k], 1) * g[2 * k + 1];
    }
    const double det = a * e - b * c;
    areauv += det * fr.area;
    if (!(det > 0.0)) {
      ++d.flipped;
      continue;
    }
    const double hp = 0.5 * std::hypot(a + e, c - b), hm = 0.5 * std::hypot(a - e, c + b);
    const double s1 = hp + hm, s2 = hp - hm;
    const double r = s1 * s2;
    const double ad = std::max(r, 1.0 / r), cd = s1 / s2;
    d.area_max = std::max(d.area_max, ad);
    d.conformal_max = std::max(d.conformal_max, cd);
    d.area_mean += fr.area * ad;
    d.conformal_mean += fr.area * cd;
    d.symmetric_dirichlet += fr.area * (s1 * s1 + s2 * s2 + 1.0 / (s1 * s1) + 1.0 / (s2 * s2));
    wsum += fr.area;
    // Corner angles and edge lengths: 3-D frame vs UV.
    const double P[3][2] = {{0.0, 0.0}, {fr.l1, 0.0}, {fr.x2, fr.y2}};
    for (int k = 0; k < 3; ++k) {
      const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      auto angle = [](double ax, double ay, double bx, double by) {
        return std::atan2(std::abs(cross2(ax, ay, bx, by)), ax * bx + ay * by);
      };
      const double th3 = angle(P[k1][0] - P[k][0], P[k1][1] - P[k][1], P[k2][0] - P[k][0],
                               P[k2][1] - P[k][1]);
      const double thu = angle(uv(v[k1], 0) - uv(v[k], 0), uv(v[k1], 1) - uv(v[k], 1),
                               uv(v[k2], 0) - uv(v[k], 0), uv(v[k2], 1) - uv(v[k], 1));
      const double err = std::abs(thu - th3) * 180.0 / std::numbers::pi;
      d.angle_error_deg_max = std::max(d.angle_error_deg_max, err);
      angle_sum += err;
      ++corners;
      const double l3 = std::hypot(P[k1][0] - P[k][0], P[k1][1] - P[k][1]);
      const double lu = std::hypot(uv(v[k1], 0) - uv(v[k], 0), uv(v[k1], 1) - uv(v[k], 1));
      d.edge_length_error_max = std::max(d.edge_length_error_max, std::abs(lu - l3) / l3);
    }
  }
  if (wsum > 0.0) {
    d.area_mean /= wsum;
    d.conformal_mean /= wsum;
    d.symmetric_dirichlet /= wsum;
  }
  if (corners > 0) d.angle_error_deg_mean = angle_sum / static_cast<double>(corners);
  d.area_ratio = area3 > 0.0 ? areauv / area3 : 0.0;
  return d;
}

}  // namespace blend::solvers
