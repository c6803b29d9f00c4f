#pragma once
// Shared inputs for the benchmark binaries, never timed:
//  * camelhead.off Loop-subdivided 0–3 times (about 11k, 45k, 180k and 720k
//    vertices), built once per process and kept in memory;
//  * the generated pipeline problem (pipeline_input): a flat bump patch of
//    resolution² vertices placed tangent to a cylinder base of about as many
//    vertices, with its segmentation, thin-plate and fitted thin-plate,
//    cached ON DISK between runs (binary float64 PLY via io::write_mesh,
//    exact round trip, plus a small text file for the segmentation) and in
//    memory within a process.
//
// Environment:
//   BLEND_BENCH_LARGE=1   add the large sizes (727k camelhead, 1M pipeline)
//   BLEND_BENCH_QUICK=1   smoke run: only the smallest size of each list
//   BLEND_BENCH_CACHE=dir cache folder (default: <build>/bench-cache)
//   BLEND_BENCH_DUMP=dir  write every camelhead twist problem used there as
//                         text (twist-<level>.{V,F,pinned,targets}, one row
//                         per line, %.17g), so that a peer library outside
//                         this project can time the very same problem
#include <Eigen/Geometry>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/atomic_file.h"
#include "io/mesh_io.h"
#include "libblend/pipeline/fit.h"
#include "libblend/core/mesh.h"
#include "libblend/pipeline/segment.h"
#include "libblend/synth/synth.h"
#include "libblend/pipeline/thinplate.h"

namespace blend::bench {

inline std::string shared_mesh_path(const std::string& name) {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("BLEND_DATA")) {
    const fs::path p = fs::path(env) / name;
    if (fs::exists(p)) return p.string();
  }
  const fs::path p = fs::path(BLEND_SOURCE_DIR) / ".." / "shared" / "data" / name;
  if (fs::exists(p)) return p.string();
  throw std::runtime_error(name + " not found: set BLEND_DATA to the shared data folder");
}

inline bool env_flag(const char* name) {
  const char* e = std::getenv(name);
  return e && std::string(e) == "1";
}
/// BLEND_BENCH_LARGE=1: the large sizes are added.
inline bool large() { return env_flag("BLEND_BENCH_LARGE"); }
/// BLEND_BENCH_QUICK=1 (bench/run --quick): smoke run, smallest size only.
inline bool quick() { return env_flag("BLEND_BENCH_QUICK"); }

/// `normal` (plus `big` when large()); only the first entry when quick().
inline std::vector<int64_t> sizes(std::vector<int64_t> normal, std::vector<int64_t> big = {}) {
  if (large()) normal.insert(normal.end(), big.begin(), big.end());
  if (quick() && normal.size() > 1) normal.resize(1);
  return normal;
}

/// Reconstruction methods to run: arap, biharmonic, lattice, or the
/// comma-separated list in BLEND_BENCH_METHODS (any registered name).
inline std::vector<std::string> reconstruction_methods() {
  std::vector<std::string> m = {"arap", "biharmonic", "lattice"};
  if (const char* e = std::getenv("BLEND_BENCH_METHODS")) {
    m.clear();
    std::stringstream ss(e);
    for (std::string s; std::getline(ss, s, ',');)
      if (!s.empty()) m.push_back(s);
  }
  return m;
}

/// Subdivision levels to run: 0, 1, 2 (11k–182k vertices), plus 3 (727k)
/// when the environment sets BLEND_BENCH_LARGE=1.
inline std::vector<int64_t> levels() { return sizes({0, 1, 2}, {3}); }

/// The shared mesh `name` (e.g. "camelhead.off") after `levels` Loop
/// subdivisions (cached per process).
inline const Mesh& subdivided(const std::string& name, int levels) {
  static std::map<std::pair<std::string, int>, std::unique_ptr<Mesh>> cache;
  auto& slot = cache[{name, levels}];
  if (!slot) {
    auto m = std::make_unique<Mesh>();
    if (levels == 0) {
      if (!OpenMesh::IO::read_mesh(*m, shared_mesh_path(name)))
        throw std::runtime_error("cannot read " + name);
    } else {
      *m = subdivided(name, levels - 1);
      OpenMesh::Subdivider::Uniform::LoopT<Mesh> loop;
      loop.attach(*m);
      loop(1);
      loop.detach();
      m->garbage_collection();
    }
    slot = std::move(m);
  }
  return *slot;
}

/// camelhead.off after `levels` Loop subdivisions (cached per process).
inline const Mesh& camelhead(int levels) { return subdivided("camelhead.off", levels); }

/// The ARAP deformation problem of the benchmarks (the setup of the libigl
/// and CGAL anchors in docs/deformation.md): camelhead(levels), every 10th
/// vertex pinned, the pinned vertices twisted about the bounding box's
/// longest axis, up to 40° (0.7 rad) across the mesh. Cached per process.
struct TwistProblem {
  MatX3 V;
  MatX3i F;
  std::vector<int> pinned;
  MatX3 targets;  ///< one row per pinned vertex
};
/// Writes `p` as text files twist-<levels>.{V,F,pinned,targets} in `dir`.
inline void dump_twist(const std::filesystem::path& dir, int levels, const TwistProblem& p) {
  std::filesystem::create_directories(dir);
  const std::string stem = (dir / ("twist-" + std::to_string(levels))).string();
  auto rows = [](const std::string& path, const auto& M) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + path);
    for (Eigen::Index r = 0; r < M.rows(); ++r) {
      for (Eigen::Index c = 0; c < M.cols(); ++c)
        std::fprintf(f, c ? " %.17g" : "%.17g", static_cast<double>(M(r, c)));
      std::fputc('\n', f);
    }
    std::fclose(f);
  };
  rows(stem + ".V", p.V);
  rows(stem + ".F", p.F);
  rows(stem + ".targets", p.targets);
  rows(stem + ".pinned",
       Eigen::Map<const Eigen::VectorXi>(p.pinned.data(), static_cast<Eigen::Index>(p.pinned.size())));
}

inline const TwistProblem& camelhead_twist(int levels) {
  static std::map<int, TwistProblem> cache;
  if (auto it = cache.find(levels); it != cache.end()) return it->second;
  const Mesh& mesh = camelhead(levels);
  TwistProblem p;
  p.V = points(mesh);
  p.F = faces(mesh);
  for (Eigen::Index i = 0; i < p.V.rows(); i += 10) p.pinned.push_back(static_cast<int>(i));
  const Eigen::RowVector3d lo = p.V.colwise().minCoeff(), hi = p.V.colwise().maxCoeff();
  Eigen::Index axis = 0;
  (hi - lo).maxCoeff(&axis);
  const Eigen::RowVector3d centre = 0.5 * (lo + hi);
  Eigen::Vector3d dir = Eigen::Vector3d::Zero();
  dir[axis] = 1.0;
  p.targets.resize(static_cast<Eigen::Index>(p.pinned.size()), 3);
  for (std::size_t k = 0; k < p.pinned.size(); ++k) {
    const Eigen::RowVector3d x = p.V.row(p.pinned[k]) - centre;
    const double s = x[axis] / (hi[axis] - lo[axis]);  // in [−½, ½]
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7 * s, dir).toRotationMatrix();
    p.targets.row(static_cast<Eigen::Index>(k)) = (R * x.transpose()).transpose() + centre;
  }
  if (const char* dir = std::getenv("BLEND_BENCH_DUMP"); dir && *dir) dump_twist(dir, levels, p);
  return cache.emplace(levels, std::move(p)).first->second;
}

// ---- on-disk cache -----------------------------------------------------------

/// Bumped whenever the content or layout of a cached file changes; part of
/// every cache file name, so stale files are never read.
constexpr int kCacheFormat = 1;

/// $BLEND_BENCH_CACHE, else BLEND_BENCH_CACHE_DEFAULT (set by CMake to
/// <build>/bench-cache), else ./bench-cache. Created on first use.
inline std::filesystem::path cache_dir() {
  namespace fs = std::filesystem;
  fs::path d;
  if (const char* e = std::getenv("BLEND_BENCH_CACHE"); e && *e)
    d = e;
  else {
#ifdef BLEND_BENCH_CACHE_DEFAULT
    d = BLEND_BENCH_CACHE_DEFAULT;
#else
    d = "bench-cache";
#endif
  }
  fs::create_directories(d);
  return d;
}

/// <cache_dir>/<key>-<what>-v<kCacheFormat><ext>, e.g. ext ".ply".
inline std::filesystem::path cache_path(const std::string& key, const std::string& what,
                                        const std::string& ext) {
  return cache_dir() / (key + "-" + what + "-v" + std::to_string(kCacheFormat) + ext);
}

/// The mesh cached under (key, what), or gen() written there first.
template <typename Gen>
Mesh cached_mesh(const std::string& key, const std::string& what, Gen&& gen) {
  const auto path = cache_path(key, what, ".ply");
  if (std::filesystem::exists(path)) return io::read_mesh(path);
  Mesh m = gen();
  io::write_mesh(m, path);
  return m;
}

// ---- the generated pipeline problem ------------------------------------------

/// Patch resolutions of the pipeline benchmarks: 100 and 317 (10,000 and
/// 100,489 patch vertices), plus 1000 (1,000,000) with BLEND_BENCH_LARGE=1.
inline std::vector<int64_t> pipeline_resolutions() { return sizes({100, 317}, {1000}); }

/// Cylinder base (radius 1, height 3, axis z) with about resolution²
/// vertices and square cells: n_around / n_along ≈ 2π / 3.
inline synth::CylinderOptions pipeline_base_options(int resolution) {
  const double n = static_cast<double>(resolution) * resolution;
  const int around = static_cast<int>(std::lround(std::sqrt(n * 2.0 * M_PI / 3.0)));
  const int along = static_cast<int>(std::lround(n / around));
  return {.radius = 1.0, .height = 3.0, .n_around = around, .n_along = along};
}

/// Flat square bump patch of side 1, six bumps (amplitude 0.04, σ 0.035,
/// seed 4), resolution² vertices.
inline synth::BumpOptions pipeline_patch_options(int resolution) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.size = 1.0;
  o.patch.seed = 4;
  o.count = 6;
  o.amplitude = 0.04;
  o.sigma = 0.035;
  return o;
}

/// Cache key: every generator parameter that matters.
inline std::string pipeline_key(int resolution) {
  const auto b = pipeline_base_options(resolution);
  const auto p = pipeline_patch_options(resolution);
  char buf[256];
  std::snprintf(buf, sizeof buf, "pipeline-bump%d-s%g-seed%llu-n%d-a%g-sig%g_cyl%dx%d-r%g-h%g",
                resolution, p.patch.size, static_cast<unsigned long long>(p.patch.seed), p.count,
                p.amplitude, p.sigma, b.n_around, b.n_along, b.radius, b.height);
  return buf;
}

/// Segmentation as the later stages need it (what the cache keeps).
struct CachedSegmentation {
  std::vector<int> feature, smooth;
  std::vector<FeatureComponent> components;
};

struct PipelineInput {
  int resolution = 0;
  std::string key;
  Mesh patch;  ///< P, tangent to the base at (1.01, 0, 1.5), facing +x
  Mesh base;
};

/// Patch and base (disk cache + per-process cache).
inline const PipelineInput& pipeline_input(int resolution) {
  static std::map<int, std::unique_ptr<PipelineInput>> cache;
  auto& slot = cache[resolution];
  if (slot) return *slot;
  auto in = std::make_unique<PipelineInput>();
  in->resolution = resolution;
  in->key = pipeline_key(resolution);
  in->base = cached_mesh(in->key, "base", [&] { return synth::cylinder(pipeline_base_options(resolution)); });
  in->patch = cached_mesh(in->key, "patch", [&] {
    synth::Patch p = synth::bump_patch(pipeline_patch_options(resolution));
    // Tangent to the cylinder (axis z) at (1, 0, 1.5), normal +x, 0.01 off.
    auto X = points(p.mesh);
    const MatX3 flat = X;
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      X.row(i) << 1.01 + flat(i, 2), flat(i, 0), 1.5 + flat(i, 1);
    return std::move(p.mesh);
  });
  slot = std::move(in);
  return *slot;
}

inline void write_segmentation(const CachedSegmentation& s, const std::filesystem::path& path) {
  std::ostringstream o;
  o.precision(17);
  o << "blend-bench-segmentation " << kCacheFormat << "\nfeature " << s.feature.size() << "\n";
  for (int v : s.feature) o << v << ' ';
  o << "\ncomponents " << s.components.size() << "\n";
  for (const auto& c : s.components) {
    o << c.touches_boundary << ' ' << c.max_score << ' ' << c.vertices.size();
    for (int v : c.vertices) o << ' ' << v;
    o << '\n';
  }
  io::write_text_atomic(path, o.str());
}

inline CachedSegmentation read_segmentation(const std::filesystem::path& path, std::size_t n) {
  std::ifstream in(path);
  std::string tag, word;
  int format = 0;
  std::size_t count = 0;
  CachedSegmentation s;
  if (!(in >> tag >> format) || tag != "blend-bench-segmentation" || format != kCacheFormat)
    throw std::runtime_error(path.string() + ": not a segmentation cache file; delete it");
  in >> word >> count;
  s.feature.resize(count);
  for (auto& v : s.feature) in >> v;
  in >> word >> count;
  s.components.resize(count);
  for (auto& c : s.components) {
    std::size_t k = 0;
    in >> c.touches_boundary >> c.max_score >> k;
    c.vertices.resize(k);
    for (auto& v : c.vertices) in >> v;
  }
  if (!in) throw std::runtime_error(path.string() + ": truncated segmentation cache file; delete it");
  std::vector<char> is_feature(n, 0);
  for (int v : s.feature) is_feature.at(static_cast<std::size_t>(v)) = 1;
  for (std::size_t v = 0; v < n; ++v)
    if (!is_feature[v]) s.smooth.push_back(static_cast<int>(v));
  return s;
}

/// Stages 1–2 of the pipeline problem: segmentation (default options) and
/// thin-plate (default options), cached on disk.
struct PipelineThinPlate {
  CachedSegmentation segmentation;
  Mesh thin_plate;  ///< 𝒫
};

inline const PipelineThinPlate& pipeline_thin_plate(int resolution) {
  static std::map<int, std::unique_ptr<PipelineThinPlate>> cache;
  auto& slot = cache[resolution];
  if (slot) return *slot;
  const PipelineInput& in = pipeline_input(resolution);
  auto t = std::make_unique<PipelineThinPlate>();
  const auto seg_path = cache_path(in.key, "segmentation", ".txt");
  const auto tp_path = cache_path(in.key, "thinplate", ".ply");
  if (std::filesystem::exists(seg_path) && std::filesystem::exists(tp_path)) {
    t->segmentation = read_segmentation(seg_path, in.patch.n_vertices());
    t->thin_plate = io::read_mesh(tp_path);
  } else {
    const SegmentResult seg = segment(in.patch);
    t->segmentation.feature = seg.feature;
    t->segmentation.smooth = seg.smooth;
    t->segmentation.components = seg.components;
    t->thin_plate = thin_plate(in.patch, seg).mesh;
    io::write_mesh(t->thin_plate, tp_path);
    write_segmentation(t->segmentation, seg_path);
  }
  slot = std::move(t);
  return *slot;
}

/// The whole fit of the pipeline problem's thin-plate (default FitOptions),
/// kept IN MEMORY per process (its region, UV maps and alignment are what
/// the region / align / map benchmarks start from; they are not serialised).
inline const FitResult& pipeline_fit(int resolution) {
  static std::map<int, std::unique_ptr<FitResult>> cache;
  auto& slot = cache[resolution];
  if (!slot)
    slot = std::make_unique<FitResult>(
        fit_thin_plate(pipeline_thin_plate(resolution).thin_plate, pipeline_input(resolution).base));
  return *slot;
}

/// 𝒫′ (the fitted thin-plate's positions), cached on disk, so that the
/// reconstruction benchmarks do not need the fit.
inline const Mesh& pipeline_fitted(int resolution) {
  static std::map<int, std::unique_ptr<Mesh>> cache;
  auto& slot = cache[resolution];
  if (!slot)
    slot = std::make_unique<Mesh>(cached_mesh(pipeline_input(resolution).key, "fitted",
                                              [&] { return pipeline_fit(resolution).fitted; }));
  return *slot;
}

}  // namespace blend::bench
