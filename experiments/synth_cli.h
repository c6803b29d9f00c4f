#pragma once
// Synthetic inputs for the blend program (generate, demo): the command-line
// view of libblend/synth/synth.h and the writer of a patch with its ground truth.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "libblend/synth/synth.h"

namespace blend::cli {

/// Options of every generator kind, as the command line sets them. Zero or
/// negative values mean "the generator's default".
struct GenerateOptions {
  std::string kind;  ///< blade cylinder sphere plane bump scratch cage noise
  int resolution = 0;
  double size = 0.0;
  std::string shape = "square";
  std::string support = "flat";
  double support_radius = 0.0;
  int count = -1;
  double amplitude = 0.0;     ///< bump amplitude, scratch depth, cage height, noise amplitude
  double feature_size = 0.0;  ///< bump σ, scratch width, cage side, noise wavelength
  std::uint64_t seed = 1;
  // Bases.
  std::string naca = "4412";
  double chord = 0.0, span = 0.0, twist = 1e300, taper = 0.0;
  double radius = 0.0, height = 0.0;
  bool capped = false;
  int subdivisions = -1;
};

/// Kinds accepted by make_base / make_patch.
bool is_patch_kind(const std::string& kind);
bool is_base_kind(const std::string& kind);

/// Throws InvalidInput for an unknown kind or a bad option.
Mesh make_base(const GenerateOptions& options);
synth::Patch make_patch(const GenerateOptions& options);
synth::BladeOptions blade_options(const GenerateOptions& options);

/// Colours a patch by its ground-truth mask (features red, support grey).
void color_by_mask(synth::Patch& patch);

/// Writes the patch mesh (coloured by the mask; PLY also gets the scalar
/// "height") and, if truth is non-empty, a JSON file with the features and
/// the per-vertex feature ids.
void write_patch(synth::Patch& patch, const std::filesystem::path& out,
                 const std::filesystem::path& truth);

nlohmann::json features_json(const synth::Patch& patch);

}  // namespace blend::cli
