// The figure registry and runner of `blend figures` (experiments/figures.h),
// plus the shared pieces of experiments/figures_support.h: CSV tables,
// scenes and their memoised transfers.
// GCC 12 reports a false -Wmaybe-uninitialized inside the options aggregates
// (as in cmd_transfer.cpp).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include "experiments/figures.h"

#include <unistd.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <set>
#include <sstream>

#include "experiments/cli.h"
#include "experiments/figures_support.h"
#include "io/atomic_file.h"
#include "io/json_io.h"
#include "io/mesh_io.h"
#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/pipeline/json.h"
#include "libblend/pipeline/region.h"
#include "solvers/common/timer.h"
#include "solvers/deform/arap.h"

namespace blend::cli::figures {

// ---------------------------------------------------------------------------
// Numbers and tables
// ---------------------------------------------------------------------------

std::string num(double v) {
  if (std::isnan(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (v == 0.0) return "0";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

Csv::Csv(std::vector<std::string> header) : header_(std::move(header)) {}

void Csv::add(std::vector<std::string> cells) {
  if (cells.size() != header_.size())
    throw InvalidInput("CSV row with " + std::to_string(cells.size()) + " cells for a header of " +
                       std::to_string(header_.size()) + " columns");
  rows_.push_back(std::move(cells));
}

namespace {
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    if (c == '"') q += '"';
    q += c;
  }
  return q + "\"";
}
}  // namespace

std::string Csv::text() const {
  std::ostringstream o;
  auto line = [&](const std::vector<std::string>& cells) {
    for (size_t i = 0; i < cells.size(); ++i) o << (i ? "," : "") << csv_field(cells[i]);
    o << "\n";
  };
  line(header_);
  for (const auto& r : rows_) line(r);
  return o.str();
}

void Csv::write(const fs::path& path) const { io::write_text_atomic(path, text()); }

// ---------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------

const char* name_of(PatchKind k) {
  switch (k) {
    case PatchKind::bumps: return "bumps";
    case PatchKind::scratches: return "scratches";
    case PatchKind::cages: return "cages";
    case PatchKind::noise: return "noise";
  }
  return "?";
}

const char* name_of(BaseKind k) {
  switch (k) {
    case BaseKind::plane: return "plane";
    case BaseKind::cylinder: return "cylinder";
    case BaseKind::blade: return "blade";
    case BaseKind::fandisk: return "fandisk";
  }
  return "?";
}

void place_patch(synth::Patch& patch, const Frame& f) {
  auto X = points(patch.mesh);
  X = (X * f.R.transpose()).rowwise() + f.origin.transpose();
  patch.support = (patch.support * f.R.transpose()).rowwise() + f.origin.transpose();
  patch.normal = patch.normal * f.R.transpose();
}

Frame frame_at(const Eigen::Vector3d& x, const Eigen::Vector3d& n_in, const Eigen::Vector3d& u_hint,
               double gap) {
  const Eigen::Vector3d n = n_in.normalized();
  Eigen::Vector3d u = u_hint - u_hint.dot(n) * n;
  if (u.norm() < 1e-9) u = n.unitOrthogonal();
  u.normalize();
  Frame f;
  f.R.col(0) = u;
  f.R.col(1) = n.cross(u);
  f.R.col(2) = n;
  f.origin = x + gap * n;
  return f;
}

int patch_resolution(const Context& ctx) { return ctx.quick() ? 41 : 81; }

namespace {

std::uint64_t seed_of(PatchKind k) {
  switch (k) {
    case PatchKind::bumps: return 7;
    case PatchKind::scratches: return 3;
    case PatchKind::cages: return 5;
    case PatchKind::noise: return 11;
  }
  return 1;
}

// The patch of a kind, size s, generated in z = 0 facing +z; feature sizes
// are fractions of s so that every base gets the same patch up to scale.
synth::Patch local_patch(PatchKind k, double s, int resolution, nlohmann::json& desc) {
  synth::PatchOptions p;
  p.size = s;
  p.resolution = resolution;
  p.seed = seed_of(k);
  desc["patch"] = {{"kind", name_of(k)}, {"size", s}, {"resolution", resolution},
                   {"seed", p.seed}, {"shape", "square"}, {"support", "flat"}};
  switch (k) {
    case PatchKind::bumps: {
      synth::BumpOptions b{.patch = p, .count = 4, .amplitude = 0.05 * s, .sigma = 0.055 * s};
      desc["patch"]["count"] = b.count;
      desc["patch"]["amplitude"] = b.amplitude;
      desc["patch"]["sigma"] = b.sigma;
      return synth::bump_patch(b);
    }
    case PatchKind::scratches: {
      synth::ScratchOptions o{.patch = p, .count = 2, .length = 0.6 * s, .width = 0.05 * s,
                              .depth = 0.015 * s};
      desc["patch"]["count"] = o.count;
      desc["patch"]["length"] = o.length;
      desc["patch"]["width"] = o.width;
      desc["patch"]["depth"] = o.depth;
      return synth::scratch_patch(o);
    }
    case PatchKind::cages: {
      synth::CageOptions o{.patch = p, .count = 2, .side = 0.18 * s, .height = 0.08 * s};
      desc["patch"]["count"] = o.count;
      desc["patch"]["side"] = o.side;
      desc["patch"]["height"] = o.height;
      return synth::cage_patch(o);
    }
    case PatchKind::noise: {
      synth::NoiseOptions o{.patch = p, .amplitude = 0.02 * s, .wavelength = 0.25 * s,
                            .octaves = 3, .band = 0.06 * s};
      desc["patch"]["amplitude"] = o.amplitude;
      desc["patch"]["wavelength"] = o.wavelength;
      desc["patch"]["octaves"] = o.octaves;
      desc["patch"]["band"] = o.band;
      return synth::noise_patch(o);
    }
  }
  throw InvalidInput("unknown patch kind");
}

// Base vertex on a smooth, gently curved part: the one whose normals within
// geodesic radius r deviate least, among every `stride`-th vertex.
int smooth_base_vertex(const Mesh& base, double r, int stride) {
  const MatX3 N = vertex_normals(base);
  int best = 0;
  double best_dev = 1e9;
  for (int v = 0; v < static_cast<int>(base.n_vertices()); v += stride) {
    const auto d = edge_geodesic_distance(base, {v}, r);
    double dev = 0.0;
    for (size_t u = 0; u < d.size(); ++u)
      if (std::isfinite(d[u]))
        dev = std::max(dev, 1.0 - N.row(v).dot(N.row(static_cast<Eigen::Index>(u))));
    if (dev < best_dev) best_dev = dev, best = v;
  }
  return best;
}

// Base vertex on a curved but crease-free part: among every `stride`-th
// vertex whose geodesic disk of radius r holds no crease vertex (a vertex
// whose normal differs by more than crease_deg from a neighbour's), the one
// with the largest normal spread in that disk; the smoothest vertex when no
// disk is crease-free.
int curved_base_vertex(const Mesh& base, double r, int stride, double crease_deg) {
  const MatX3 N = vertex_normals(base);
  const double cos_crease = std::cos(crease_deg * M_PI / 180.0);
  std::vector<std::uint8_t> crease(base.n_vertices(), 0);
  for (const auto v : base.vertices())
    for (const auto w : base.vv_range(v))
      if (N.row(v.idx()).dot(N.row(w.idx())) < cos_crease) crease[static_cast<size_t>(v.idx())] = 1;
  int best = -1;
  double best_dev = -1.0;
  for (int v = 0; v < static_cast<int>(base.n_vertices()); v += stride) {
    const auto d = edge_geodesic_distance(base, {v}, r);
    double dev = 0.0;
    bool ok = true;
    for (size_t u = 0; u < d.size() && ok; ++u)
      if (std::isfinite(d[u])) {
        if (crease[u]) ok = false;
        dev = std::max(dev, 1.0 - N.row(v).dot(N.row(static_cast<Eigen::Index>(u))));
      }
    if (ok && dev > best_dev) best_dev = dev, best = v;
  }
  return best >= 0 ? best : smooth_base_vertex(base, r, stride);
}

nlohmann::json frame_json(const Frame& f) {
  nlohmann::json R = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) R.push_back({f.R(i, 0), f.R(i, 1), f.R(i, 2)});
  return {{"rotation", R}, {"origin", {f.origin.x(), f.origin.y(), f.origin.z()}}};
}

}  // namespace

Context::Context(FiguresOptions options) : options_(std::move(options)) {}

std::optional<fs::path> Context::fandisk_path() const {
  if (options_.data_dir.empty()) return std::nullopt;
  const fs::path p = options_.data_dir / "fandisk.obj";
  if (fs::is_regular_file(p)) return p;
  return std::nullopt;
}

bool Context::has_base(BaseKind k) const { return k != BaseKind::fandisk || fandisk_path(); }

const Scene& Context::scene(PatchKind pk, BaseKind bk) {
  const auto key = std::make_pair(static_cast<int>(pk), static_cast<int>(bk));
  if (auto it = scenes_.find(key); it != scenes_.end()) return *it->second;
  auto s = std::make_unique<Scene>();
  s->patch_kind = pk;
  s->base_kind = bk;
  const bool q = quick();
  nlohmann::json& d = s->description;
  switch (bk) {
    case BaseKind::plane: {
      synth::PlaneOptions o{.size_x = 2.0, .size_y = 2.0, .nx = q ? 61 : 121, .ny = q ? 61 : 121};
      s->base = synth::plane(o);
      s->patch_size = 1.0;
      s->frame = frame_at({0, 0, 0}, {0, 0, 1}, {1, 0, 0}, 0.02 * s->patch_size);
      d["base"] = {{"kind", "plane"}, {"size", 2.0}, {"nx", o.nx}, {"ny", o.ny}};
      break;
    }
    case BaseKind::cylinder: {
      synth::CylinderOptions o{.radius = 0.6, .height = 2.4, .n_around = q ? 80 : 160,
                               .n_along = q ? 50 : 100};
      s->base = synth::cylinder(o);
      s->patch_size = 1.0;
      // u wraps around the axis, v runs along it.
      s->frame = frame_at({o.radius, 0, 0.5 * o.height}, {1, 0, 0}, {0, 1, 0},
                          0.02 * s->patch_size);
      d["base"] = {{"kind", "cylinder"}, {"radius", o.radius}, {"height", o.height},
                   {"n_around", o.n_around}, {"n_along", o.n_along}};
      break;
    }
    case BaseKind::blade: {
      synth::BladeOptions o;
      o.n_around = q ? 96 : 192;
      o.n_span = q ? 48 : 96;
      s->base = synth::blade(o);
      s->patch_size = 0.4 * o.chord;
      // The leading-edge vertex at mid-span (synth::blade's vertex layout);
      // u along the span, v wraps around the nose (as blend demo).
      const int k = (o.n_span - 1) / 2;
      const int le = k * o.n_around + o.n_around / 2;
      const MatX3 N = vertex_normals(s->base);
      s->frame = frame_at(points(s->base).row(le).transpose(), N.row(le).transpose(), {0, 0, 1},
                          0.02 * o.chord);
      d["base"] = {{"kind", "blade"},        {"naca", "4412"},         {"chord", o.chord},
                   {"span", o.span},          {"twist_deg", o.twist_deg}, {"taper", o.taper},
                   {"n_around", o.n_around},  {"n_span", o.n_span},   {"anchor_vertex", le}};
      break;
    }
    case BaseKind::fandisk: {
      const auto path = fandisk_path();
      if (!path) throw InvalidInput("fandisk.obj not found (pass --data DIR or set BLEND_DATA)");
      s->base = io::read_mesh(*path);
      s->patch_size = 0.8;
      const int v = curved_base_vertex(s->base, 0.6, 7, 20.0);
      const MatX3 N = vertex_normals(s->base);
      const Eigen::Vector3d n = N.row(v).transpose();
      const Eigen::Vector3d hint =
          std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
      s->frame = frame_at(points(s->base).row(v).transpose(), n, hint, 0.02 * s->patch_size);
      d["base"] = {{"kind", "fandisk"}, {"file", file_entry(*path)}, {"anchor_vertex", v},
                   {"anchor_rule", "largest normal spread within geodesic 0.6 without a crease "
                                   "(neighbour normals > 20 deg apart), every 7th vertex"}};
      break;
    }
  }
  s->patch = local_patch(pk, s->patch_size, patch_resolution(*this), d);
  place_patch(s->patch, s->frame);
  d["placement"] = frame_json(s->frame);
  d["placement"]["gap_over_patch_size"] = 0.02;
  if (bk == BaseKind::blade) d["placement"]["gap_over_patch_size"] = 0.02 / 0.4;
  auto& ref = *s;
  scenes_[key] = std::move(s);
  return ref;
}

TransferOptions Context::transfer_options(PatchKind, const std::string& method,
                                          bool paper) const {
  TransferOptions t;
  if (paper) {
    t.segment.split = SplitMethod::paper;
    t.reconstruct.tail_anchor_fraction = 0.0;
  }
  t.solver = "cholmod";
  t.num_threads = options_.threads;
  t.reconstruct.method = method;
  t.reconstruct.num_threads = options_.threads;
  t.progress = [](const std::string& line) { log("      " + line); };
  return t;
}

double arap_energy_per_area(const Mesh& rest, const Eigen::Ref<const MatX3>& deformed,
                            const std::vector<int>& constrained) {
  const MatX3 V0 = points(rest);
  const MatX3i F = faces(rest);
  solvers::RowMatX3 targets(static_cast<Eigen::Index>(constrained.size()), 3);
  for (size_t k = 0; k < constrained.size(); ++k)
    targets.row(static_cast<Eigen::Index>(k)) = deformed.row(constrained[k]);
  solvers::ArapOptions o;
  o.max_iterations = 0;
  o.num_threads = 1;
  const solvers::RowMatX3 guess = deformed;
  const auto r = solvers::arap_deform(V0, F, constrained, targets, guess, o);
  const double area = surface_area(rest);
  return r.energy.empty() || area <= 0 ? 0.0 : r.energy.front() / area;
}

const MethodRun& Context::run(PatchKind pk, BaseKind bk, const std::string& method, bool paper) {
  const std::string key =
      std::string(name_of(pk)) + "/" + name_of(bk) + "/" + method + (paper ? "/paper" : "");
  if (auto it = runs_.find(key); it != runs_.end()) return *it->second;
  const Scene& s = scene(pk, bk);
  log("    transfer " + key + " (" + std::to_string(s.patch.mesh.n_vertices()) + " patch, " +
      std::to_string(s.base.n_vertices()) + " base vertices)");
  const Timer t0;
  auto r = std::make_unique<MethodRun>();
  r->method = method;
  r->result = transfer(s.patch.mesh, s.base, {}, transfer_options(pk, method, paper));
  r->metrics = measure_distortion(s.patch.mesh, r->result.thin_plate.mesh, r->result.blended,
                                  r->result.fit.fitted, r->result.segmentation, &s.base);
  r->arap_energy = arap_energy_per_area(s.patch.mesh, points(r->result.blended),
                                        r->result.segmentation.smooth);
  r->seconds = t0.seconds();
  run_seconds_[key] = r->seconds;
  auto& ref = *r;
  runs_[key] = std::move(r);
  return ref;
}

MaskScore mask_score(const std::vector<std::uint8_t>& pred, const std::vector<std::uint8_t>& truth) {
  if (pred.size() != truth.size()) throw InvalidInput("mask sizes differ");
  MaskScore m;
  for (size_t i = 0; i < pred.size(); ++i) {
    m.predicted += pred[i] != 0;
    m.truth += truth[i] != 0;
    m.both += pred[i] != 0 && truth[i] != 0;
  }
  const int uni = m.predicted + m.truth - m.both;
  m.iou = uni > 0 ? static_cast<double>(m.both) / uni : 1.0;
  m.precision = m.predicted > 0 ? static_cast<double>(m.both) / m.predicted : 0.0;
  m.recall = m.truth > 0 ? static_cast<double>(m.both) / m.truth : 0.0;
  return m;
}

void write_mesh(const FigureRecord& rec, const Mesh& mesh, const std::string& file,
                const std::vector<double>* scalar, const std::string& scalar_name) {
  io::WriteOptions o;
  if (scalar) {
    o.scalar = scalar;
    o.scalar_name = scalar_name.empty() ? "scalar" : scalar_name;
  }
  io::write_mesh(mesh, rec.dir / file, o);
}

void add_metrics(KeyValues& kv, const std::string& p, const MethodRun& r) {
  const auto& m = r.metrics;
  kv.add(p + "feature_components", static_cast<int>(m.components.size()))
      .add(p + "tilt_change_max_deg", m.tilt_change_max)
      .add(p + "tilt_change_mean_deg", m.tilt_change_mean)
      .add(p + "shape_rms", m.shape_rms)
      .add(p + "shape_max", m.shape_max)
      .add(p + "rigid_residual_max", m.rigid_residual_max)
      .add(p + "rigid_residual_mean", m.rigid_residual_mean)
      .add(p + "edge_ratio_p05", m.stretch.edge_ratio[1])
      .add(p + "edge_ratio_p95", m.stretch.edge_ratio[3])
      .add(p + "area_ratio_p05", m.stretch.area_ratio[1])
      .add(p + "area_ratio_p95", m.stretch.area_ratio[3])
      .add(p + "support_flipped_faces", m.stretch.flipped_faces)
      .add(p + "arap_energy_per_area", r.arap_energy)
      .add(p + "base_distance_rms_rel", m.base.rms_relative)
      .add(p + "base_distance_max_rel", m.base.max_relative)
      .add(p + "flipped_faces", r.result.reconstruction.flipped_faces)
      .add(p + "iterations", r.result.reconstruction.iterations)
      .add(p + "converged", r.result.reconstruction.converged);
}

// ---------------------------------------------------------------------------
// Registry and runner
// ---------------------------------------------------------------------------

namespace {

struct Entry {
  FigureInfo info;
  void (*run)(Context&, FigureRecord&);
};

const std::vector<Entry>& registry() {
  static const std::vector<Entry> r = {
      {{"fig03_thinplate", "3, 8", "bump patch, one smoothing step, thin-plate"}, fig03_thinplate},
      {{"fig04_biharmonic", "4", "biharmonic deformation of a displaced centre vertex"},
       fig04_biharmonic},
      {{"fig05_arap_vs_biharmonic", "5", "bumps onto a cylinder: biharmonic vs ARAP"},
       fig05_arap_vs_biharmonic},
      {{"fig07_segmentation", "7", "score R and the segmentation map"}, fig07_segmentation},
      {{"fig09_references", "9", "placement references (closest pairs)"}, fig09_references},
      {{"fig10_region", "10", "thin-plate and the base region cut for blending"}, fig10_region},
      {{"fig11_uv_maps", "11", "thin-plate and its planarisation"}, fig11_uv_maps},
      {{"fig12_fitted", "12", "aligned UV maps and the fitted thin-plate"}, fig12_fitted},
      {{"fig13_reconstruction", "13", "segmentation carried onto the fitted thin-plate; P'"},
       fig13_reconstruction},
      {{"fig14_tilt", "14", "one bump: original, ARAP, biharmonic (local frame)"}, fig14_tilt},
      {{"fig15_stitch", "15", "patch stitched into a coarse base"}, fig15_stitch},
      {{"fig16_morph", "16", "coarse base morphed onto the wrapped patch"}, fig16_morph},
      {{"fig17_blade_bumps", "17", "bumps onto the blade's leading edge"}, fig17_blade_bumps},
      {{"fig18_blade_scratches", "18", "scratches onto the blade's leading edge"},
       fig18_blade_scratches},
      {{"fig19_cage_segmentation", "19", "cage patch segmentation"}, fig19_cage_segmentation},
      {{"fig20_cage_blend", "20", "cages blended onto a cylinder"}, fig20_cage_blend},
      {{"fig21_noise", "21", "noise texture blended onto a curved base"}, fig21_noise},
      {{"table_results", "-", "methods x patches x bases: distortion metrics"}, table_results},
  };
  return r;
}

std::string names_line() {
  std::string s;
  for (const auto& e : registry()) s += (s.empty() ? "" : ", ") + e.info.name;
  return s;
}

// <source root>: the nearest ancestor of the running program that holds
// the sources (libblend/core/mesh.h, experiments/figures.cpp): a build tree inside
// the checkout.
fs::path source_root() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    for (fs::path p = exe.parent_path(); !p.empty(); p = p.parent_path()) {
      if (fs::is_regular_file(p / "libblend" / "mesh.h") &&
          fs::is_regular_file(p / "experiments" / "figures.cpp"))
        return p;
      if (p == p.root_path()) break;
    }
  }
  const fs::path here = fs::path(__FILE__);
  if (here.is_absolute()) return here.parent_path().parent_path();
  return {};
}

}  // namespace

std::vector<FigureInfo> figure_list() {
  std::vector<FigureInfo> v;
  for (const auto& e : registry()) v.push_back(e.info);
  return v;
}

fs::path default_data_dir() {
  if (const char* env = std::getenv("BLEND_DATA"); env && *env && fs::is_directory(env))
    return fs::path(env);
  const fs::path root = source_root();
  if (!root.empty()) {
    const fs::path p = root / ".." / "shared" / "data";
    if (fs::is_directory(p)) return fs::weakly_canonical(p);
  }
  return {};
}

nlohmann::json run_figures(const FiguresOptions& options, const std::string& command_line) {
  if (options.out.empty()) throw InvalidInput("--out: an output directory is required");
  if (options.threads < 1)
    throw InvalidInput("--threads must be at least 1, got " + std::to_string(options.threads));
  std::vector<const Entry*> selected;
  if (options.only.empty()) {
    for (const auto& e : registry()) selected.push_back(&e);
  } else {
    std::set<std::string> wanted;
    for (const auto& n : options.only) {
      const auto it = std::find_if(registry().begin(), registry().end(),
                                   [&](const Entry& e) { return e.info.name == n; });
      if (it == registry().end())
        throw InvalidInput("--only: unknown figure '" + n + "'; the figures are: " + names_line());
      wanted.insert(n);
    }
    for (const auto& e : registry())
      if (wanted.count(e.info.name)) selected.push_back(&e);
  }

  fs::create_directories(options.out);
  Context ctx(options);
  nlohmann::json manifest = manifest_header("figures");
  manifest["command_line"] = command_line;
  manifest["options"] = {{"out", options.out.string()},
                         {"only", options.only},
                         {"data_dir", options.data_dir.string()},
                         {"quick", options.quick},
                         {"threads", options.threads},
                         {"solver", "cholmod"}};
  if (const auto f = ctx.fandisk_path()) manifest["inputs"]["fandisk"] = file_entry(*f);
  else manifest["inputs"]["fandisk"] = "not found";
  manifest["figures"] = nlohmann::json::array();
  Csv timings({"figure", "item", "seconds"});
  std::exception_ptr first_failure;
  double total = 0.0;
  for (const Entry* e : selected) {
    const auto& name = e->info.name;
    log("blend figures: " + name);
    FigureRecord rec;
    rec.dir = options.out / name;
    fs::create_directories(rec.dir);
    const auto before = ctx.run_seconds();
    const Timer t0;
    std::string status = "ok";
    try {
      e->run(ctx, rec);
    } catch (const std::exception& ex) {
      status = std::string("failed: ") + ex.what();
      log("blend figures: " + name + " " + status);
      if (!first_failure) first_failure = std::current_exception();
    }
    const double secs = t0.seconds();
    total += secs;
    nlohmann::json fig = {{"name", name},   {"paper_figures", e->info.paper},
                          {"title", e->info.title}, {"status", status},
                          {"seconds", secs}, {"options", rec.options},
                          {"seeds", rec.seeds},     {"inputs", rec.inputs},
                          {"notes", rec.notes}};
    // Transfers computed during this figure (memoised ones belong to the
    // figure that ran them first).
    nlohmann::json runs = nlohmann::json::object();
    for (const auto& [k, v] : ctx.run_seconds())
      if (!before.count(k)) {
        runs[k] = v;
        timings.add({name, "transfer " + k, cell(v)});
      }
    fig["transfers_seconds"] = runs;
    for (const auto& [item, s] : rec.item_seconds) timings.add({name, item, cell(s)});
    timings.add({name, "total", cell(secs)});
    std::vector<fs::path> files;
    for (const auto& f : fs::directory_iterator(rec.dir))
      if (f.is_regular_file()) files.push_back(f.path());
    std::sort(files.begin(), files.end());
    fig["outputs"] = nlohmann::json::array();
    for (const auto& f : files) fig["outputs"].push_back(file_entry(f));
    manifest["figures"].push_back(fig);
    log("blend figures: " + name + " " + status + " (" + fmt(secs) + " s)");
  }
  manifest["total_seconds"] = total;
  timings.add({"all", "total", cell(total)});
  timings.write(options.out / "timings.csv");
  io::write_json(options.out / "manifest.json", finite_json(manifest));
  if (first_failure) std::rethrow_exception(first_failure);
  return manifest;
}

}  // namespace blend::cli::figures
