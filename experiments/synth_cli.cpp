#include "experiments/synth_cli.h"

#include <cctype>

#include "io/json_io.h"
#include "io/mesh_io.h"
#include "libblend/core/errors.h"

namespace blend::cli {

namespace {

synth::PatchOptions patch_options(const GenerateOptions& o) {
  synth::PatchOptions p;
  if (o.shape == "square")
    p.shape = synth::PatchShape::square;
  else if (o.shape == "disk")
    p.shape = synth::PatchShape::disk;
  else
    throw InvalidInput("--shape must be square or disk, got '" + o.shape + "'");
  if (o.support == "flat")
    p.support = synth::SupportKind::flat;
  else if (o.support == "cylinder")
    p.support = synth::SupportKind::cylinder;
  else if (o.support == "sphere")
    p.support = synth::SupportKind::sphere;
  else
    throw InvalidInput("--support must be flat, cylinder or sphere, got '" + o.support + "'");
  if (o.size > 0) p.size = o.size;
  if (o.resolution > 0) p.resolution = o.resolution;
  if (o.support_radius > 0) p.support_radius = o.support_radius;
  p.seed = o.seed;
  return p;
}

const char* kind_name(synth::FeatureKind k) {
  switch (k) {
    case synth::FeatureKind::bump: return "bump";
    case synth::FeatureKind::scratch: return "scratch";
    case synth::FeatureKind::cage: return "cage";
    case synth::FeatureKind::noise: return "noise";
  }
  return "?";
}

}  // namespace

bool is_patch_kind(const std::string& k) {
  return k == "bump" || k == "scratch" || k == "cage" || k == "noise";
}
bool is_base_kind(const std::string& k) {
  return k == "blade" || k == "cylinder" || k == "sphere" || k == "plane";
}

synth::BladeOptions blade_options(const GenerateOptions& o) {
  synth::BladeOptions b;
  if (o.naca.size() != 4 || !std::all_of(o.naca.begin(), o.naca.end(),
                                         [](char c) { return std::isdigit(c) != 0; }))
    throw InvalidInput("--naca must be four digits (e.g. 4412), got '" + o.naca + "'");
  b.max_camber = (o.naca[0] - '0') / 100.0;
  b.camber_position = (o.naca[1] - '0') / 10.0;
  b.thickness = std::stoi(o.naca.substr(2)) / 100.0;
  if (b.max_camber == 0) b.camber_position = 0.4;  // unused without camber
  if (o.chord > 0) b.chord = o.chord;
  if (o.span > 0) b.span = o.span;
  if (o.twist < 1e299) b.twist_deg = o.twist;
  if (o.taper > 0) b.taper = o.taper;
  if (o.resolution > 0) {
    b.n_around = 2 * ((o.resolution + 1) / 2);
    b.n_span = std::max(2, o.resolution / 2);
  }
  return b;
}

Mesh make_base(const GenerateOptions& o) {
  if (o.kind == "blade") return synth::blade(blade_options(o));
  if (o.kind == "cylinder") {
    synth::CylinderOptions c;
    if (o.radius > 0) c.radius = o.radius;
    if (o.height > 0) c.height = o.height;
    if (o.resolution > 0) {
      c.n_around = o.resolution;
      c.n_along = std::max(2, o.resolution / 2);
    }
    c.capped = o.capped;
    return synth::cylinder(c);
  }
  if (o.kind == "sphere") {
    synth::SphereOptions s;
    if (o.radius > 0) s.radius = o.radius;
    if (o.subdivisions >= 0) s.subdivisions = o.subdivisions;
    return synth::sphere(s);
  }
  if (o.kind == "plane") {
    synth::PlaneOptions p;
    if (o.size > 0) p.size_x = p.size_y = o.size;
    if (o.resolution > 0) p.nx = p.ny = o.resolution;
    return synth::plane(p);
  }
  throw InvalidInput("unknown base kind '" + o.kind + "' (blade, cylinder, sphere, plane)");
}

synth::Patch make_patch(const GenerateOptions& o) {
  const auto p = patch_options(o);
  if (o.kind == "bump") {
    synth::BumpOptions b{.patch = p};
    if (o.count >= 0) b.count = o.count;
    if (o.amplitude != 0) b.amplitude = o.amplitude;
    if (o.feature_size > 0) b.sigma = o.feature_size;
    return synth::bump_patch(b);
  }
  if (o.kind == "scratch") {
    synth::ScratchOptions s{.patch = p};
    if (o.count >= 0) s.count = o.count;
    if (o.amplitude > 0) s.depth = o.amplitude;
    if (o.feature_size > 0) s.width = o.feature_size;
    return synth::scratch_patch(s);
  }
  if (o.kind == "cage") {
    synth::CageOptions c{.patch = p};
    if (o.count >= 0) c.count = o.count;
    if (o.amplitude > 0) c.height = o.amplitude;
    if (o.feature_size > 0) c.side = o.feature_size;
    return synth::cage_patch(c);
  }
  if (o.kind == "noise") {
    synth::NoiseOptions n{.patch = p};
    if (o.amplitude > 0) n.amplitude = o.amplitude;
    if (o.feature_size > 0) n.wavelength = o.feature_size;
    return synth::noise_patch(n);
  }
  throw InvalidInput("unknown patch kind '" + o.kind + "' (bump, scratch, cage, noise)");
}

void color_by_mask(synth::Patch& patch) {
  auto& m = patch.mesh;
  m.request_vertex_colors();
  for (auto v : m.vertices())
    m.set_color(v, patch.feature_mask[v.idx()] ? Mesh::Color(220, 60, 40)
                                               : Mesh::Color(180, 180, 180));
}

nlohmann::json features_json(const synth::Patch& patch) {
  nlohmann::json fs = nlohmann::json::array();
  for (const auto& f : patch.features) {
    fs.push_back({{"kind", kind_name(f.kind)},
                  {"center", {f.center.x(), f.center.y()}},
                  {"amplitude", f.amplitude},
                  {"sigma", f.sigma},
                  {"radius", f.radius},
                  {"width", f.width},
                  {"length", f.length},
                  {"direction", {f.direction.x(), f.direction.y()}},
                  {"bend", f.bend}});
  }
  return fs;
}

void write_patch(synth::Patch& patch, const std::filesystem::path& out,
                 const std::filesystem::path& truth) {
  color_by_mask(patch);
  io::WriteOptions w;
  if (io::mesh_format(out) == io::MeshFormat::Ply) {
    w.scalar_name = "height";
    w.scalar = &patch.height;
  }
  io::write_mesh(patch.mesh, out, w);
  if (truth.empty()) return;
  nlohmann::json j{{"mesh", out.string()},
                   {"features", features_json(patch)},
                   {"feature_id", patch.feature_id},
                   {"height", patch.height}};
  io::write_json(truth, j);
}

}  // namespace blend::cli
