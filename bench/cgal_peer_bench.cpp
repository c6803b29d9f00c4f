// Peer comparison with CGAL 5.5 (Debian's libcgal-dev, header-only) on the
// same meshes, the same constrained sets and targets and the same iteration
// counts. Built when the CMake option BLEND_BENCH_CGAL is on (the default
// when CGAL is found). CGAL is included in this file only.
//
// (a) ARAP deformation: CGAL::Surface_mesh_deformation<Surface_mesh,
//     Default, Default, CGAL::SPOKES_AND_RIMS> (weights: its default
//     Single_cotangent_weight, the cotangent of the angle opposite each
//     half-edge, unclamped; solver: its default Eigen SparseLU with COLAMD;
//     rotations: its default Eigen polar decomposition) against our
//     solvers::ArapDeformer with ArapEnergy::SpokesAndRims (c = ½ cot per
//     triangle edge: the same energy up to the factor 2, which does not
//     change the minimiser; cotangents clamped at ±1e4, never reached on
//     these meshes) and the cholmod backend. Region of interest: every
//     vertex. Both start from the rest positions with the constrained
//     vertices moved to their targets; CGAL's first global step uses the
//     identity rotations, ours the rotations fitted to that start, so after a
//     few iterations the results differ by a little (agreement_* counters).
//     Problems:
//       reconstruct/<res>  the pipeline's stage 8: the bump patch P of
//                          bench_support.h (res² vertices), I_smooth
//                          constrained to the fitted thin-plate 𝒫′
//       twist/<level>      camelhead Loop-subdivided `level` times, every
//                          10th vertex constrained, moved by a 40° twist
//                          about the long axis (as arap_bench)
//     Timed (manual time = precompute + kIterations iterations):
//       precompute_s   CGAL: ROI/control insertion + preprocess() (Laplacian
//                      assembly + SparseLU); ours: precompute() (cell data +
//                      CHOLMOD analysis and factorization of K_ff)
//       per_iter_s     CGAL: deform(kIterations, tolerance 0) / kIterations
//                      (the target setting included); ours: solve() with
//                      tolerance 0, max_iterations kIterations, / kIterations
//                      (its initial local step and per-iteration energy included)
//     Ours runs on 1 thread (like CGAL) and on 2 (ours/…/2).
//
// (b) ARAP parameterization: CGAL::Surface_mesh_parameterization::
//     ARAP_parameterizer_3<Surface_mesh> (λ = 1000, i.e. the ARAP limit;
//     MVC start with the border on a circle; one vertex fixed; SparseLU,
//     which it refactors for u and v in every iteration; tolerance 0 so it
//     runs exactly the iterations asked) against our solvers::
//     ArapParameterizer (Tutte start, flip-preventing line search, CHOLMOD
//     factored once; relative and energy tolerance 0), on a generated disk
//     bump patch on a sphere of radius 1 (synth::bump_patch, disk shape,
//     diameter 1): about 10k and 100k vertices. CGAL's parameterize() is one
//     call, so its fixed cost and per-iteration cost are separated by timing
//     1 and 1 + kIterations iterations; ours reports them itself.
//
// (c) Time to answer (BM_TimeToAnswer/<who>/<problem>): the wall time,
//     precompute included, until the energy is within 1e-6 (relative) of
//     the reference energy E*, our energy after kReferenceIterations
//     iterations from the same start (each result evaluated by our code).
//     Deformation: CGAL runs deform(1, 0) again and again (each call starts
//     from the previous result), ours one solve() of up to
//     kReferenceIterations iterations, plain (ours/…) or
//     Anderson-accelerated (ours-anderson5/…); the time is the precompute
//     plus the solve up to the first iteration that reaches the target
//     (the solve's own per-iteration timings). Parameterization: CGAL's
//     parameterize() is one call, so it is run with n = 1, 2, 4, … and then
//     bisected to the smallest n that reaches the target; its time is that
//     of the n-iteration call. Counters: seconds, iterations, reached (0
//     when kReferenceIterations did not reach the target), energy_ratio
//     (E at the answer / E*). BM_AnswerRatio/<ours…>/<problem>: CGAL's
//     seconds / ours.
//
// BM_PeerRatio/<ours|ours-2t>/<name> (registered last) reports CGAL time /
// our time for precompute, per iteration and total (precompute + 10
// iterations) of every problem measured before it, in wall time (*_ratio)
// and in process CPU time (*_cpu_ratio: all threads; the one to read when
// the machine is shared, since wall time then depends on the load); ratio >
// 1: ours is faster. bench/run's summary prints them from the JSON.
//
// Agreement counters: agreement_rms = RMS distance between CGAL's and our
// result over the bounding-box diagonal (parameterization: after the best
// rigid 2-D alignment of CGAL's map onto ours); energy_ratio = E(CGAL
// result) / E(our result), both evaluated by our code (deformation: our
// spokes-and-rims energy with the best rotations; parameterization: our
// normalised ARAP energy, NaN when CGAL's map has a flipped triangle).
//
//   GLIBC_TUNABLES=glibc.malloc.mmap_threshold=268435456:glibc.malloc.trim_threshold=4294967295 \
//     OPENBLAS_NUM_THREADS=1 build/bench/cgal_peer_bench
#include <benchmark/benchmark.h>

#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_deformation.h>
#include <CGAL/Surface_mesh_parameterization/ARAP_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/parameterize.h>

#include <Eigen/Geometry>
#include <time.h>

#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/align.h"
#include "libblend/synth/synth.h"
#include "solvers/common/timer.h"
#include "solvers/deform/arap.h"
#include "solvers/deform/arap_param.h"

namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point3 = Kernel::Point_3;
using Point2 = Kernel::Point_2;
using SM = CGAL::Surface_mesh<Point3>;
using VI = SM::Vertex_index;
using blend::solvers::RowMatX3;
using blend::solvers::RowMatX3i;
namespace bb = blend::bench;

constexpr int kIterations = 10;

// Wall and process CPU seconds (all threads) since construction.
struct Stopwatch {
  blend::Timer wall_timer;
  double cpu0 = cpu_now();
  static double cpu_now() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
  }
  double wall() const { return wall_timer.seconds(); }
  double cpu() const { return cpu_now() - cpu0; }
};

SM to_surface_mesh(const RowMatX3& V, const RowMatX3i& F) {
  SM sm;
  sm.reserve(static_cast<SM::size_type>(V.rows()), static_cast<SM::size_type>(3 * F.rows() / 2 + V.rows()),
             static_cast<SM::size_type>(F.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i) sm.add_vertex(Point3(V(i, 0), V(i, 1), V(i, 2)));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (sm.add_face(VI(F(f, 0)), VI(F(f, 1)), VI(F(f, 2))) == SM::null_face())
      throw std::runtime_error("CGAL Surface_mesh rejected face " + std::to_string(f));
  return sm;
}

double bbox_diagonal(const RowMatX3& V) {
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

// ---- timings shared with BM_PeerRatio ----------------------------------------

// Wall and CPU seconds of the fixed part and of one iteration.
struct Timing {
  double precompute = 0, per_iter = 0, precompute_cpu = 0, per_iter_cpu = 0;
  double total() const { return precompute + kIterations * per_iter; }
  double total_cpu() const { return precompute_cpu + kIterations * per_iter_cpu; }
  void add(double pre, double pre_cpu, double it, double it_cpu) {
    precompute += pre;
    precompute_cpu += pre_cpu;
    per_iter += it;
    per_iter_cpu += it_cpu;
  }
  void divide(int runs) {
    precompute /= runs;
    precompute_cpu /= runs;
    per_iter /= runs;
    per_iter_cpu /= runs;
  }
  void report(benchmark::State& state) const {
    state.counters["precompute_s"] = precompute;
    state.counters["per_iter_s"] = per_iter;
    state.counters["precompute_cpu_s"] = precompute_cpu;
    state.counters["per_iter_cpu_s"] = per_iter_cpu;
  }
};
std::map<std::string, Timing>& timings() {
  static std::map<std::string, Timing> t;
  return t;
}

// ---- (a) ARAP deformation ----------------------------------------------------

struct DeformProblem {
  RowMatX3 V;
  RowMatX3i F;
  std::vector<int> constrained;
  RowMatX3 targets;
  SM sm;
};

const DeformProblem& reconstruct_problem(int res) {
  static std::map<int, DeformProblem> cache;
  if (auto it = cache.find(res); it != cache.end()) return it->second;
  const auto& in = bb::pipeline_input(res);
  const auto& tp = bb::pipeline_thin_plate(res);
  const auto fitted = blend::points(bb::pipeline_fitted(res));
  DeformProblem p;
  p.V = blend::points(in.patch);
  p.F = blend::faces(in.patch);
  p.constrained = tp.segmentation.smooth;
  p.targets.resize(static_cast<Eigen::Index>(p.constrained.size()), 3);
  for (std::size_t k = 0; k < p.constrained.size(); ++k)
    p.targets.row(static_cast<Eigen::Index>(k)) = fitted.row(p.constrained[k]);
  p.sm = to_surface_mesh(p.V, p.F);
  return cache.emplace(res, std::move(p)).first->second;
}

const DeformProblem& twist_problem(int level) {
  static std::map<int, DeformProblem> cache;
  if (auto it = cache.find(level); it != cache.end()) return it->second;
  const auto& t = bb::camelhead_twist(level);
  DeformProblem p;
  p.V = t.V;
  p.F = t.F;
  p.constrained = t.pinned;
  p.targets = t.targets;
  p.sm = to_surface_mesh(p.V, p.F);
  return cache.emplace(level, std::move(p)).first->second;
}

const DeformProblem& deform_problem(int kind, int size) {
  return kind == 0 ? reconstruct_problem(size) : twist_problem(size);
}
std::string deform_name(int kind, int size) {
  return std::string(kind == 0 ? "reconstruct/" : "twist/") + std::to_string(size);
}

using CgalDeform = CGAL::Surface_mesh_deformation<SM, CGAL::Default, CGAL::Default, CGAL::SPOKES_AND_RIMS>;

struct CgalDeformRun {
  RowMatX3 positions;
  double precompute = 0, solve = 0, precompute_cpu = 0, solve_cpu = 0;
  bool ok = false;
};

CgalDeformRun cgal_deform(const DeformProblem& p, int iterations) {
  CgalDeformRun r;
  SM sm = p.sm;  // CGAL deforms the mesh in place
  const Stopwatch t0;
  CgalDeform d(sm);
  d.insert_roi_vertices(sm.vertices().begin(), sm.vertices().end());
  for (int v : p.constrained) d.insert_control_vertex(VI(v));
  r.ok = d.preprocess();
  r.precompute = t0.wall();
  r.precompute_cpu = t0.cpu();
  if (!r.ok) return r;
  const Stopwatch t1;
  for (std::size_t k = 0; k < p.constrained.size(); ++k) {
    const auto t = p.targets.row(static_cast<Eigen::Index>(k));
    d.set_target_position(VI(p.constrained[k]), Point3(t[0], t[1], t[2]));
  }
  d.deform(static_cast<unsigned>(iterations), 0.0);
  r.solve = t1.wall();
  r.solve_cpu = t1.cpu();
  r.positions.resize(p.V.rows(), 3);
  for (VI v : sm.vertices()) {
    const Point3& q = sm.point(v);
    r.positions.row(static_cast<Eigen::Index>(v.idx())) << q.x(), q.y(), q.z();
  }
  return r;
}

blend::solvers::ArapOptions our_arap_options(int iterations, int threads) {
  blend::solvers::ArapOptions o;
  o.energy = blend::solvers::ArapEnergy::SpokesAndRims;
  o.tolerance = 0.0;
  o.max_iterations = iterations;
  o.num_threads = threads;
  o.backend = "cholmod";
  return o;
}

template <typename Fn>
bool guarded(benchmark::State& state, Fn&& fn) {
  try {
    fn();
    return true;
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return false;
  }
}

void BM_CgalArap(benchmark::State& state) {
  const int kind = static_cast<int>(state.range(0)), size = static_cast<int>(state.range(1));
  const DeformProblem* p = nullptr;
  if (!guarded(state, [&] { p = &deform_problem(kind, size); })) {
    for (auto _ : state) {
    }
    return;
  }
  CgalDeformRun r;
  Timing t;
  int runs = 0;
  for (auto _ : state) {
    r = cgal_deform(*p, kIterations);
    if (!r.ok) {
      state.SkipWithError("CGAL preprocess() failed");
      break;
    }
    state.SetIterationTime(r.precompute + r.solve);
    t.add(r.precompute, r.precompute_cpu, r.solve / kIterations, r.solve_cpu / kIterations);
    ++runs;
  }
  if (!runs) return;
  t.divide(runs);
  timings()["cgal/" + deform_name(kind, size)] = t;
  // Agreement with ours (1 thread, same iterations), evaluated by our code.
  blend::solvers::ArapDeformer ours;
  ours.precompute(p->V, p->F, p->constrained, our_arap_options(kIterations, 0));
  const auto mine = ours.solve(p->targets);
  ours.set_options(our_arap_options(0, 0));
  const auto theirs = ours.solve(p->targets, r.positions);
  state.counters["agreement_rms"] =
      std::sqrt((r.positions - mine.positions).rowwise().squaredNorm().mean()) / bbox_diagonal(p->V);
  state.counters["energy_ratio"] = theirs.energy.front() / mine.energy.back();
  t.report(state);
  state.counters["vertices"] = static_cast<double>(p->V.rows());
  state.counters["constrained"] = static_cast<double>(p->constrained.size());
  state.counters["iterations"] = kIterations;
  state.SetLabel("CGAL SPOKES_AND_RIMS, SparseLU");
}

void BM_OursArap(benchmark::State& state) {
  const int kind = static_cast<int>(state.range(0)), size = static_cast<int>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  const DeformProblem* p = nullptr;
  if (!guarded(state, [&] { p = &deform_problem(kind, size); })) {
    for (auto _ : state) {
    }
    return;
  }
  Timing t;
  int runs = 0;
  blend::solvers::ArapResult r;
  for (auto _ : state) {
    blend::solvers::ArapDeformer arap;
    const Stopwatch t0;
    arap.precompute(p->V, p->F, p->constrained, our_arap_options(kIterations, threads));
    const double pre = t0.wall(), pre_cpu = t0.cpu();
    const Stopwatch t1;
    r = arap.solve(p->targets);
    const double solve = t1.wall(), solve_cpu = t1.cpu();
    state.SetIterationTime(pre + solve);
    t.add(pre, pre_cpu, solve / kIterations, solve_cpu / kIterations);
    ++runs;
  }
  t.divide(runs);
  timings()["ours" + std::string(threads == 1 ? "" : "-2t") + "/" + deform_name(kind, size)] = t;
  t.report(state);
  state.counters["energy"] = r.energy.back();
  state.counters["vertices"] = static_cast<double>(p->V.rows());
  state.counters["constrained"] = static_cast<double>(p->constrained.size());
  state.counters["iterations"] = r.iterations;
  state.counters["threads"] = threads;
  state.SetLabel("ours SpokesAndRims, cholmod");
}

// Both run to kAgreementIterations on the 10k reconstruct problem: do they
// reach the same minimiser?
constexpr int kAgreementIterations = 100;
void BM_ArapAgreement(benchmark::State& state) {
  const int kind = static_cast<int>(state.range(0)), size = static_cast<int>(state.range(1));
  const DeformProblem* p = nullptr;
  if (!guarded(state, [&] { p = &deform_problem(kind, size); })) {
    for (auto _ : state) {
    }
    return;
  }
  CgalDeformRun c;
  blend::solvers::ArapResult mine, theirs;
  for (auto _ : state) {
    c = cgal_deform(*p, kAgreementIterations);
    blend::solvers::ArapDeformer ours;
    ours.precompute(p->V, p->F, p->constrained, our_arap_options(kAgreementIterations, 0));
    mine = ours.solve(p->targets);
    ours.set_options(our_arap_options(0, 0));
    theirs = ours.solve(p->targets, c.positions);
  }
  state.counters["agreement_rms"] =
      std::sqrt((c.positions - mine.positions).rowwise().squaredNorm().mean()) / bbox_diagonal(p->V);
  state.counters["energy_ratio"] = theirs.energy.front() / mine.energy.back();
  state.counters["iterations"] = kAgreementIterations;
}

// ---- (b) ARAP parameterization -------------------------------------------------

struct ParamProblem {
  RowMatX3 V;
  RowMatX3i F;
  SM sm;
};

// Disk bump patch on a unit sphere: resolution 117 → 10,267 vertices,
// 365 → 99,919.
const ParamProblem& param_problem(int resolution) {
  static std::map<int, ParamProblem> cache;
  if (auto it = cache.find(resolution); it != cache.end()) return it->second;
  blend::Mesh m = bb::cached_mesh("peer-disk" + std::to_string(resolution) + "-sphere1-bumps5", "param", [&] {
    blend::synth::BumpOptions o;
    o.patch.shape = blend::synth::PatchShape::disk;
    o.patch.resolution = resolution;
    o.patch.size = 1.0;
    o.patch.support = blend::synth::SupportKind::sphere;
    o.patch.support_radius = 1.0;
    o.patch.seed = 7;
    o.count = 5;
    o.amplitude = 0.03;
    o.sigma = 0.04;
    return blend::synth::bump_patch(o).mesh;
  });
  ParamProblem p;
  p.V = blend::points(m);
  p.F = blend::faces(m);
  p.sm = to_surface_mesh(p.V, p.F);
  return cache.emplace(resolution, std::move(p)).first->second;
}

struct CgalParamRun {
  blend::solvers::MatX2 uv;
  double seconds = 0, cpu = 0;
  bool ok = false;
};

CgalParamRun cgal_parameterize(const ParamProblem& p, unsigned iterations) {
  namespace SMP = CGAL::Surface_mesh_parameterization;
  using Param = SMP::ARAP_parameterizer_3<SM>;
  CgalParamRun r;
  SM sm = p.sm;
  auto uvmap = sm.add_property_map<VI, Point2>("v:uv").first;
  const Stopwatch t0;
  const auto bhd = CGAL::Polygon_mesh_processing::longest_border(sm).first;
  Param param(Param::Border_parameterizer(), Param::Solver_traits(), 1000.0, iterations, 0.0);
  r.ok = SMP::parameterize(sm, param, bhd, uvmap) == SMP::OK;
  r.seconds = t0.wall();
  r.cpu = t0.cpu();
  r.uv.resize(p.V.rows(), 2);
  for (VI v : sm.vertices()) r.uv.row(static_cast<Eigen::Index>(v.idx())) << uvmap[v].x(), uvmap[v].y();
  return r;
}

blend::solvers::ArapParamOptions our_param_options(int iterations, int threads) {
  blend::solvers::ArapParamOptions o;
  o.max_iterations = iterations;
  o.relative_tolerance = 0.0;
  o.energy_tolerance = 0.0;
  o.threads = threads;
  o.record_history = false;
  return o;
}

void BM_CgalArapParam(benchmark::State& state) {
  const ParamProblem& p = param_problem(static_cast<int>(state.range(0)));
  CgalParamRun one, many;
  Timing t;
  int runs = 0;
  for (auto _ : state) {
    one = cgal_parameterize(p, 1);
    many = cgal_parameterize(p, 1 + kIterations);
    if (!one.ok || !many.ok) {
      state.SkipWithError("CGAL parameterize() did not return OK");
      break;
    }
    const double per = (many.seconds - one.seconds) / kIterations;
    const double per_cpu = (many.cpu - one.cpu) / kIterations;
    state.SetIterationTime(many.seconds - per);  // fixed cost + kIterations iterations
    t.add(one.seconds - per, one.cpu - per_cpu, per, per_cpu);
    ++runs;
  }
  if (!runs) return;
  t.divide(runs);
  const std::string name = "param/" + std::to_string(state.range(0));
  timings()["cgal/" + name] = t;
  // Agreement: CGAL's map after 1 + kIterations iterations vs ours (same count).
  const CgalParamRun& c = many;
  blend::solvers::ArapParameterizer ours;
  ours.precompute(p.V, p.F, our_param_options(1 + kIterations, 0));
  blend::solvers::MatX2 uv = ours.initialize();
  const auto mine = ours.solve(uv);
  // Best rigid motion of CGAL's map onto ours (and of its mirror image).
  const auto fit = blend::solvers::procrustes_2d(c.uv, uv);
  blend::solvers::MatX2 mirrored = c.uv;
  mirrored.col(0) *= -1.0;
  const auto fit_m = blend::solvers::procrustes_2d(mirrored, uv);
  const bool mirror = fit_m.rms < fit.rms;
  const double diag = (uv.colwise().maxCoeff() - uv.colwise().minCoeff()).norm();
  state.counters["agreement_rms"] = std::min(fit.rms, fit_m.rms) / diag;
  state.counters["mirrored"] = mirror;
  double theirs = std::numeric_limits<double>::quiet_NaN();
  try {
    blend::solvers::ArapParameterizer eval;
    eval.precompute(p.V, p.F, our_param_options(0, 0));
    blend::solvers::MatX2 cu = mirror ? mirrored : c.uv;
    theirs = eval.solve(cu).energy;
  } catch (const std::exception&) {
    // A flipped triangle in CGAL's map: our solve() refuses it; NaN.
  }
  state.counters["energy_ratio"] = theirs / mine.energy;
  t.report(state);
  state.counters["vertices"] = static_cast<double>(p.V.rows());
  state.counters["iterations"] = kIterations;
  state.SetLabel("CGAL ARAP_parameterizer_3, lambda 1000, SparseLU");
}

void BM_OursArapParam(benchmark::State& state) {
  const ParamProblem& p = param_problem(static_cast<int>(state.range(0)));
  const int threads = static_cast<int>(state.range(1));
  Timing t;
  int runs = 0;
  blend::solvers::ArapParamReport r;
  for (auto _ : state) {
    blend::solvers::ArapParameterizer ours;
    const Stopwatch t0;
    ours.precompute(p.V, p.F, our_param_options(kIterations, threads));
    blend::solvers::MatX2 uv = ours.initialize();
    const double pre = t0.wall(), pre_cpu = t0.cpu();
    const Stopwatch t1;
    r = ours.solve(uv);
    const double solve = t1.wall(), solve_cpu = t1.cpu();
    state.SetIterationTime(pre + solve);
    t.add(pre, pre_cpu, solve / kIterations, solve_cpu / kIterations);
    ++runs;
  }
  t.divide(runs);
  timings()["ours" + std::string(threads == 1 ? "" : "-2t") + "/param/" + std::to_string(state.range(0))] = t;
  t.report(state);  // precompute = precompute() + the Tutte start
  state.counters["energy"] = r.energy;
  state.counters["flipped"] = r.flipped;
  state.counters["vertices"] = static_cast<double>(p.V.rows());
  state.counters["iterations"] = r.iterations;
  state.counters["threads"] = threads;
  state.SetLabel("ours ArapParameterizer, Tutte start, cholmod");
}

// ---- (c) time to answer ----------------------------------------------------------

constexpr int kReferenceIterations = 500;
/// The solvers timed to the answer, by `who`: CGAL, ours plain, ours with Anderson (m = 5).
const char* const kAnswerWho[] = {"cgal", "ours", "ours-anderson5"};
constexpr double kAnswerTolerance = 1e-6;

struct Answer {
  double seconds = 0;
  int iterations = 0;
  bool reached = false;
  double energy_ratio = 0;
};
std::map<std::string, Answer>& answers() {
  static std::map<std::string, Answer> a;
  return a;
}
void report_answer(benchmark::State& state, const std::string& key, const Answer& a) {
  answers()[key] = a;
  state.SetIterationTime(a.seconds);
  state.counters["seconds"] = a.seconds;
  state.counters["iterations"] = a.iterations;
  state.counters["reached"] = a.reached ? 1 : 0;
  state.counters["energy_ratio"] = a.energy_ratio;
}

/// E*: our energy after kReferenceIterations plain iterations (cached).
double deform_reference(int kind, int size, const DeformProblem& p) {
  static std::map<std::string, double> cache;
  const std::string key = deform_name(kind, size);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  blend::solvers::ArapDeformer arap;
  arap.precompute(p.V, p.F, p.constrained, our_arap_options(kReferenceIterations, 0));
  const double e = arap.solve(p.targets).energy.back();
  return cache[key] = e;
}

/// who: 0 CGAL, 1 ours plain, 2 ours with Anderson (m = 5); 1 thread.
void BM_TimeToAnswer(benchmark::State& state, int who, int kind, int size) {
  const DeformProblem* p = nullptr;
  if (!guarded(state, [&] { p = &deform_problem(kind, size); })) {
    for (auto _ : state) {
    }
    return;
  }
  const double target = deform_reference(kind, size, *p) * (1.0 + kAnswerTolerance);
  Answer a;
  for (auto _ : state) {
    a = Answer{};
    if (who == 0) {
      SM sm = p->sm;
      blend::Timer t0;
      CgalDeform d(sm);
      d.insert_roi_vertices(sm.vertices().begin(), sm.vertices().end());
      for (int v : p->constrained) d.insert_control_vertex(VI(v));
      if (!d.preprocess()) {
        state.SkipWithError("CGAL preprocess() failed");
        return;
      }
      for (std::size_t k = 0; k < p->constrained.size(); ++k) {
        const auto t = p->targets.row(static_cast<Eigen::Index>(k));
        d.set_target_position(VI(p->constrained[k]), Point3(t[0], t[1], t[2]));
      }
      a.seconds = t0.seconds();
      blend::solvers::ArapDeformer eval;  // our energy of CGAL's iterate, not timed
      eval.precompute(p->V, p->F, p->constrained, our_arap_options(0, 0));
      RowMatX3 X(p->V.rows(), 3);
      while (a.iterations < kReferenceIterations) {
        blend::Timer t;
        d.deform(1, 0.0);
        a.seconds += t.seconds();
        ++a.iterations;
        for (VI v : sm.vertices()) {
          const Point3& q = sm.point(v);
          X.row(static_cast<Eigen::Index>(v.idx())) << q.x(), q.y(), q.z();
        }
        const double e = eval.solve(p->targets, X).energy.front();
        a.energy_ratio = e / (target / (1.0 + kAnswerTolerance));
        if (e <= target) {
          a.reached = true;
          break;
        }
      }
    } else {
      auto o = our_arap_options(kReferenceIterations, 1);
      o.anderson = who == 2 ? 5 : 0;
      blend::Timer t0;
      blend::solvers::ArapDeformer arap;
      arap.precompute(p->V, p->F, p->constrained, o);
      const double pre = t0.seconds();
      // Stop at the target: run to it, then time only what it took.
      const auto r = arap.solve(p->targets);
      a.seconds = pre + (r.solve_seconds - std::accumulate(r.iteration_seconds.begin(),
                                                            r.iteration_seconds.end(), 0.0));
      for (int k = 1; k <= r.iterations; ++k) {
        a.seconds += r.iteration_seconds[static_cast<std::size_t>(k - 1)];
        a.iterations = k;
        a.energy_ratio = r.energy[static_cast<std::size_t>(k)] / (target / (1.0 + kAnswerTolerance));
        if (r.energy[static_cast<std::size_t>(k)] <= target) {
          a.reached = true;
          break;
        }
      }
    }
  }
  report_answer(state, std::string(kAnswerWho[who]) + "/" + deform_name(kind, size), a);
  state.counters["vertices"] = static_cast<double>(p->V.rows());
}

/// Parameterization: E* is our map's energy after kReferenceIterations
/// iterations (who: 0 CGAL, 1 ours plain, 2 ours Anderson m = 5).
void BM_ParamTimeToAnswer(benchmark::State& state, int who, int resolution) {
  const ParamProblem& p = param_problem(resolution);
  static std::map<int, double> reference;
  if (!reference.count(resolution)) {
    blend::solvers::ArapParameterizer ours;
    ours.precompute(p.V, p.F, our_param_options(kReferenceIterations, 0));
    blend::solvers::MatX2 uv = ours.initialize();
    reference[resolution] = ours.solve(uv).energy;
  }
  const double reference_energy = reference[resolution];
  const double target = reference_energy * (1.0 + kAnswerTolerance);
  Answer a;
  for (auto _ : state) {
    a = Answer{};
    if (who == 0) {
      blend::solvers::ArapParameterizer eval;
      eval.precompute(p.V, p.F, our_param_options(0, 0));
      // Our energy of CGAL's map after n iterations (+inf when flipped).
      std::map<int, std::pair<double, double>> runs;  // n -> (energy, seconds)
      auto run = [&](int n) {
        if (auto it = runs.find(n); it != runs.end()) return it->second;
        const CgalParamRun c = cgal_parameterize(p, static_cast<unsigned>(n));
        double e = std::numeric_limits<double>::infinity();
        try {
          blend::solvers::MatX2 uv = c.uv;
          e = eval.solve(uv).energy;
        } catch (const std::exception&) {
          blend::solvers::MatX2 uv = c.uv;  // mirrored map
          uv.col(0) *= -1.0;
          try {
            e = eval.solve(uv).energy;
          } catch (const std::exception&) {
          }
        }
        return runs[n] = {e, c.seconds};
      };
      int hi = 1;
      while (hi < kReferenceIterations && run(hi).first > target) hi *= 2;
      hi = std::min(hi, kReferenceIterations);
      if (run(hi).first <= target) {
        int lo = hi / 2;  // run(lo) misses the target (or lo = 0)
        while (hi - lo > 1) {
          const int mid = (lo + hi) / 2;
          (run(mid).first <= target ? hi : lo) = mid;
        }
        a.reached = true;
      }
      a.iterations = hi;
      a.seconds = run(hi).second;
      a.energy_ratio = run(hi).first / reference_energy;
    } else {
      auto o = our_param_options(kReferenceIterations, 1);
      o.anderson = who == 2 ? 5 : 0;
      o.record_history = true;
      blend::Timer t0;
      blend::solvers::ArapParameterizer ours;
      ours.precompute(p.V, p.F, o);
      blend::solvers::MatX2 uv = ours.initialize();
      const double pre = t0.seconds();
      const auto r = ours.solve(uv);
      // The iterations are timed as a whole: the answer's share of them.
      const auto& h = r.energy_history;
      a.iterations = r.iterations;
      for (std::size_t k = 1; k < h.size(); ++k)
        if (h[k] <= target) {
          a.iterations = static_cast<int>(k);
          a.reached = true;
          break;
        }
      a.seconds = pre + r.seconds_per_iteration() * a.iterations;
      a.energy_ratio = h[static_cast<std::size_t>(a.iterations)] / reference_energy;
    }
  }
  report_answer(state, std::string(kAnswerWho[who]) + "/param/" + std::to_string(resolution), a);
  state.counters["vertices"] = static_cast<double>(p.V.rows());
}

void BM_AnswerRatio(benchmark::State& state, const std::string& ours, const std::string& name) {
  for (auto _ : state) {
  }
  const auto& a = answers();
  const auto c = a.find("cgal/" + name), o = a.find(ours + "/" + name);
  if (c == a.end() || o == a.end()) {
    state.SkipWithError(("no answers for " + name + " (filtered out?)").c_str());
    return;
  }
  state.counters["answer_ratio"] = c->second.seconds / o->second.seconds;
  state.counters["cgal_s"] = c->second.seconds;
  state.counters["ours_s"] = o->second.seconds;
  state.counters["both_reached"] = c->second.reached && o->second.reached ? 1 : 0;
  state.SetLabel("CGAL time / " + ours + " time to within 1e-6 of E*");
}

// ---- ratios ----------------------------------------------------------------------

void BM_PeerRatio(benchmark::State& state, const std::string& name, const std::string& ours_prefix) {
  for (auto _ : state) {
  }
  const auto& t = timings();
  const auto c = t.find("cgal/" + name), o = t.find(ours_prefix + "/" + name);
  if (c == t.end() || o == t.end()) {
    state.SkipWithError(("no timings for " + name + " (filtered out?)").c_str());
    return;
  }
  const Timing &a = c->second, &b = o->second;
  state.counters["precompute_ratio"] = a.precompute / b.precompute;
  state.counters["per_iter_ratio"] = a.per_iter / b.per_iter;
  state.counters["total_ratio"] = a.total() / b.total();
  state.counters["precompute_cpu_ratio"] = a.precompute_cpu / b.precompute_cpu;
  state.counters["per_iter_cpu_ratio"] = a.per_iter_cpu / b.per_iter_cpu;
  state.counters["total_cpu_ratio"] = a.total_cpu() / b.total_cpu();
  state.counters["cgal_total_s"] = a.total();
  state.counters["ours_total_s"] = b.total();
  state.counters["cgal_total_cpu_s"] = a.total_cpu();
  state.counters["ours_total_cpu_s"] = b.total_cpu();
  state.SetLabel("CGAL time / " + ours_prefix + " time, " + std::to_string(kIterations) + " iterations");
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> names;
  auto reg = [](benchmark::internal::Benchmark* b, int iterations) {
    b->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(iterations);
  };
  // (a) deformation: reconstruct problem at res 100 / 317 (1000), twist at
  // camelhead levels 0 / 2 (3).
  for (int kind = 0; kind < 2; ++kind) {
    const auto sizes = kind == 0 ? bb::pipeline_resolutions() : bb::sizes({0, 2}, {3});
    for (int64_t s : sizes) {
      const int it = (kind == 0 ? s >= 300 : s >= 2) ? 1 : 3;
      reg(benchmark::RegisterBenchmark("BM_CgalArap", BM_CgalArap)->Args({kind, s}), it);
      for (int64_t threads : {1, 2})
        reg(benchmark::RegisterBenchmark("BM_OursArap", BM_OursArap)->Args({kind, s, threads}), it);
      names.push_back(deform_name(kind, static_cast<int>(s)));
    }
  }
  benchmark::RegisterBenchmark("BM_ArapAgreement", BM_ArapAgreement)
      ->Args({0, 100})->Unit(benchmark::kMillisecond)->Iterations(1);
  // (b) parameterization: 10k and 100k disks.
  for (int64_t r : bb::sizes({117, 365})) {
    reg(benchmark::RegisterBenchmark("BM_CgalArapParam", BM_CgalArapParam)->Args({r}), 1);
    for (int64_t threads : {1, 2})
      reg(benchmark::RegisterBenchmark("BM_OursArapParam", BM_OursArapParam)->Args({r, threads}), r >= 300 ? 1 : 3);
    names.push_back("param/" + std::to_string(r));
  }
  // (c) time to answer: reconstruct at res 100 (317), twist at levels 0 (2),
  // parameterization at 10k.
  std::vector<std::string> answer_names;
  for (int kind = 0; kind < 2; ++kind)
    for (int64_t s : kind == 0 ? bb::sizes({100}, {317}) : bb::sizes({0}, {2})) {
      for (int who = 0; who < 3; ++who)
        reg(benchmark::RegisterBenchmark(
                ("BM_TimeToAnswer/" + std::string(kAnswerWho[who]) + "/" + deform_name(kind, static_cast<int>(s)))
                    .c_str(),
                BM_TimeToAnswer, who, kind, static_cast<int>(s)),
            1);
      answer_names.push_back(deform_name(kind, static_cast<int>(s)));
    }
  for (int who = 0; who < 3; ++who)
    reg(benchmark::RegisterBenchmark(
            ("BM_ParamTimeToAnswer/" + std::string(kAnswerWho[who]) + "/param/117").c_str(),
            BM_ParamTimeToAnswer, who, 117),
        1);
  answer_names.push_back("param/117");
  for (const auto& n : answer_names)
    for (const char* ours : {"ours", "ours-anderson5"})
      benchmark::RegisterBenchmark(("BM_AnswerRatio/" + std::string(ours) + "/" + n).c_str(), BM_AnswerRatio,
                                   std::string(ours), n)
          ->Iterations(1);
  for (const auto& n : names)
    for (const char* ours : {"ours", "ours-2t"})
      benchmark::RegisterBenchmark(("BM_PeerRatio/" + std::string(ours) + "/" + n).c_str(), BM_PeerRatio, n,
                                   std::string(ours))
          ->Iterations(1);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
