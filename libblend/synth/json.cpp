// JSON form of the generators' options (see json.h), through the strict
// header-only readers every options struct uses.
#include "libblend/synth/json.h"

#include "libblend/pipeline/json_detail.h"
#include "libblend/synth/synth.h"

namespace blend::synth {

using json = nlohmann::json;

BLEND_DEFINE_ENUM(PatchShape, {PatchShape::square, "square"}, {PatchShape::disk, "disk"})
BLEND_DEFINE_ENUM(SupportKind, {SupportKind::flat, "flat"}, {SupportKind::cylinder, "cylinder"},
                  {SupportKind::sphere, "sphere"})
BLEND_DEFINE_ENUM(FeatureKind, {FeatureKind::bump, "bump"}, {FeatureKind::scratch, "scratch"},
                  {FeatureKind::cage, "cage"}, {FeatureKind::noise, "noise"})

BLEND_DEFINE_OPTIONS(BladeOptions, max_camber, camber_position, thickness, chord, span, twist_deg,
                     taper, twist_axis, n_around, n_span)
BLEND_DEFINE_OPTIONS(CylinderOptions, radius, height, n_around, n_along, capped)
BLEND_DEFINE_OPTIONS(SphereOptions, radius, subdivisions)
BLEND_DEFINE_OPTIONS(PlaneOptions, size_x, size_y, nx, ny)
BLEND_DEFINE_OPTIONS(PatchOptions, shape, size, resolution, support, support_radius, seed,
                     mask_fraction)
BLEND_DEFINE_OPTIONS(BumpOptions, patch, count, amplitude, sigma)
BLEND_DEFINE_OPTIONS(ScratchOptions, patch, count, length, width, depth, max_bend_deg, fade)
BLEND_DEFINE_OPTIONS(CageOptions, patch, count, side, height, vertical_walls)
BLEND_DEFINE_OPTIONS(NoiseOptions, patch, amplitude, wavelength, octaves, persistence, lacunarity,
                     band)

void to_json(json& j, const Feature& f) {
  j = {{"kind", f.kind},           {"center", f.center},       {"amplitude", f.amplitude},
       {"sigma", f.sigma},         {"radius", f.radius},       {"width", f.width},
       {"length", f.length},       {"direction", f.direction}, {"bend", f.bend},
       {"fade", f.fade},           {"wavelength", f.wavelength}, {"octaves", f.octaves},
       {"persistence", f.persistence}, {"lacunarity", f.lacunarity}, {"seed", f.seed}};
}

}  // namespace blend::synth
