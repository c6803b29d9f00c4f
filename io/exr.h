#pragma once
// OpenEXR files: float images with named channels and typed header
// attributes (ExrImage), and libblend's displacement maps on top of them
// (libblend/maps/displacement.h has the layout, frame and units; docs/
// displacement-maps.md the file format).
//
// Displacement map files. One scan-line part, ZIP-compressed (lossless),
// data window = display window = (0, 0) … (width−1, height−1), increasing y
// order, so file row 0 is DisplacementMap row 0 (v = uv_max.y, the top).
// Channels (pixel type FLOAT): "X", "Y", "Z", "height", "mask". Attributes:
//   blend.format     string  "libblend displacement map 1"
//   blend.uvMin      v2d     DisplacementMap::uv_min
//   blend.uvMax      v2d     DisplacementMap::uv_max
//   blend.origin     v2d     DisplacementMap::origin
//   blend.uvToWorld  double  DisplacementMap::uv_to_world
//   blend.frame      string  DisplacementMap::frame
//   blend.source     string  DisplacementMap::source
//   blend.software   string  DisplacementMap::software
// Every value round-trips exactly (channels are float32 in memory too,
// metadata double / string).
//
// Errors: blend::IoError naming the file for a missing or unreadable file,
// a file that is not OpenEXR, a truncated or corrupt file, a missing
// channel, a missing attribute or one of the wrong type ("blend.uvMin must
// be v2d, found string"), a multi-part / deep / tiled-only file the reader
// cannot handle, and invalid content (non-finite texel values, texels that
// are not square, uv_max ≤ uv_min, uv_to_world ≤ 0, mask outside [0, 1]).
// Writing is atomic (io/atomic_file.h): a failed write leaves no file; an
// invalid map throws InvalidInput before anything is written.
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "libblend/maps/displacement.h"

namespace blend::io {

/// A header attribute value: string, int, double (float attributes read as
/// double), 2-D or 3-D vector (v2f/v3f read as double vectors).
using ExrAttribute = std::variant<std::string, int, double, Eigen::Vector2d, Eigen::Vector3d>;

/// Name of an attribute value's type as OpenEXR spells it: "string", "int",
/// "double", "v2d", "v3d".
const char* exr_attribute_type(const ExrAttribute& value);

/// A float image: named channels of width·height values, row-major, row 0
/// the top (OpenEXR's increasing-y order), plus custom header attributes.
struct ExrImage {
  int width = 0;
  int height = 0;
  /// Channel name → values (std::map: OpenEXR stores channels sorted by name).
  std::map<std::string, std::vector<float>> channels;
  /// Custom attributes. Reading fills those of a supported type other than
  /// OpenEXR's required ones (channels, compression, dataWindow,
  /// displayWindow, lineOrder, pixelAspectRatio, screenWindowCenter,
  /// screenWindowWidth); attributes of other types are skipped.
  std::map<std::string, ExrAttribute> attributes;
};

/// Writes `image` atomically as a scan-line EXR with FLOAT channels (ZIP
/// compression). InvalidInput, nothing written: no channel, a channel with
/// the wrong size, an empty image or an empty channel/attribute name, an
/// attribute named like a required one. IoError naming the file otherwise.
void write_exr(const ExrImage& image, const std::filesystem::path& path);

/// Reads every channel of a scan-line or tiled single-part EXR file as
/// float (HALF and UINT channels are converted). IoError naming the file.
ExrImage read_exr(const std::filesystem::path& path);

/// Value of the blend.format attribute.
inline constexpr const char* kDisplacementFormat = "libblend displacement map 1";

/// The file image of a map (channels and attributes as in the header
/// comment). Checks the map first (InvalidInput).
ExrImage to_exr_image(const DisplacementMap& map);

/// The map stored in an image; IoError (prefixed by `name`, e.g. the file)
/// for a missing channel or attribute, a wrong attribute type or format
/// marker, or invalid content.
DisplacementMap from_exr_image(const ExrImage& image, const std::string& name);

/// write_exr(to_exr_image(map), path).
void write_displacement_exr(const DisplacementMap& map, const std::filesystem::path& path);

/// from_exr_image(read_exr(path), path).
DisplacementMap read_displacement_exr(const std::filesystem::path& path);

}  // namespace blend::io
