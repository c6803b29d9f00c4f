#pragma once
// JSON form of the generators' options and of a feature's analytic
// description (nlohmann::json ADL serializers; conventions of
// libblend/pipeline/json.h: keys are the field names, enums lower-case
// strings, reading is strict and starts from the defaults).
#include <nlohmann/json_fwd.hpp>

namespace blend::synth {

struct BladeOptions;
struct CylinderOptions;
struct SphereOptions;
struct PlaneOptions;
struct PatchOptions;
struct BumpOptions;
struct ScratchOptions;
struct CageOptions;
struct NoiseOptions;
struct Feature;
enum class PatchShape;
enum class SupportKind;
enum class FeatureKind;

#define BLEND_SYNTH_JSON(Type)                        \
  void to_json(nlohmann::json& j, const Type& value); \
  void from_json(const nlohmann::json& j, Type& value)
BLEND_SYNTH_JSON(PatchShape);
BLEND_SYNTH_JSON(SupportKind);
BLEND_SYNTH_JSON(FeatureKind);
BLEND_SYNTH_JSON(BladeOptions);
BLEND_SYNTH_JSON(CylinderOptions);
BLEND_SYNTH_JSON(SphereOptions);
BLEND_SYNTH_JSON(PlaneOptions);
BLEND_SYNTH_JSON(PatchOptions);
BLEND_SYNTH_JSON(BumpOptions);
BLEND_SYNTH_JSON(ScratchOptions);
BLEND_SYNTH_JSON(CageOptions);
BLEND_SYNTH_JSON(NoiseOptions);
#undef BLEND_SYNTH_JSON
void to_json(nlohmann::json& j, const Feature& value);

}  // namespace blend::synth
