#pragma once
// Headless, deterministic images of triangle meshes (PNG), for figures and
// visual checks. No display server, no GL driver: a software z-buffer
// rasterizer, so the same input gives bit-identical bytes on every machine
// and every run (see docs/rendering.md).
//
// Pipeline (render):
//   * Camera. View::azimuth_deg / elevation_deg give the direction FROM the
//     scene centre TO the camera, with z up:
//       d = (cos el · cos az, cos el · sin az, sin el).
//     The image's right axis is always r = (-sin az, cos az, 0) and its up
//     axis is u = d × r (the projection of +z for |el| < 90). Examples:
//     az = 0, el = 0 looks from +x towards -x (right = +y, up = +z);
//     az = -90, el = 0 looks from -y (right = +x, up = +z);
//     az = -90, el = 90 looks down from +z with +x right and +y up (a plan
//     view of the xy plane as drawn on paper).
//     Orthographic by default; View::perspective uses a pinhole camera (see
//     Framing).
//   * Framing. automatic_framing: the vertices of all items are projected
//     on the image axes; their extent along right/up is centred in the image
//     and scaled (one scale for both axes) so that it spans the image minus
//     `margin` (a fraction of the width / height) on each side of its
//     limiting axis: the object touches the margin band on that axis.
//     Otherwise the view is centred on View::center and `extent` world units
//     fit the smaller image side (minus the margins). Perspective: the
//     camera looks at the centre of the bounding box from the distance at
//     which the bounding sphere (farthest vertex) fills the 30° field of
//     view inside the margins; with automatic framing the image is then
//     zoomed and shifted so that the projected vertices span the margins as
//     in the orthographic case. Manual perspective framing: the sphere of
//     diameter `extent` around `center` fills the smaller side.
//   * Shading. Lambert + ambient with a headlight (the light comes from the
//     camera), two-sided (back faces are lit as front faces, so open patches
//     look right from either side): colour = base · (0.25 + 0.75 |n·l|).
//     Face normals (flat shading); the base colour is interpolated per pixel
//     for scalars and vertex colours.
//   * Colour precedence per item: scalar (through the colour map) >
//     vertex_colors > face_colors > color. Scalars share one range across
//     all items: [scalar_min, scalar_max] where given, else the min/max of
//     all finite scalars; a NaN scalar value is drawn grey (128,128,128).
//   * Wireframe: samples within half an output pixel of a triangle edge
//     are darkened (lines about 1 px wide, drawn as part of the face, so
//     occluded edges stay hidden). On meshes with triangles of a few pixels
//     the wireframe covers most of the surface.
//   * Anti-aliasing: rendered at supersample× the size, then box-filtered
//     down (integer average with rounding).
//   * Colour bar (colorbar = true and some item has a scalar): a vertical
//     bar of the colour map at the right edge, low values at the bottom.
//     It is drawn over the image; leave room with a wider margin.
//   * Determinism: single-threaded, fixed traversal order (items, then
//     faces in index order), ties in depth keep the first face drawn.
//
// Errors (InvalidInput, nothing rendered): empty item list, a null mesh, a
// mesh without faces, a non-finite vertex, scalar / vertex_colors /
// face_colors with a size other than n_vertices / n_vertices / n_faces,
// width or height outside [16, 16384], supersample outside [1, 8], an
// unknown colour map, scalar_min >= scalar_max (when both are given), a
// non-positive or non-finite extent or a non-finite center, a margin outside
// [0, 0.45], non-finite angles.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "libblend/core/mesh.h"

namespace blend::io {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

/// An 8-bit RGB image.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  ///< row-major, top row first, 3 bytes per pixel
  /// Pixel (x, y), x to the right, y down from the top row. InvalidInput
  /// when out of range.
  Rgb at(int x, int y) const;
  bool operator==(const Image&) const = default;
};

/// One mesh of a scene and how to colour it.
struct RenderItem {
  const Mesh* mesh = nullptr;
  std::vector<double> scalar;       ///< optional, one per vertex → colour map (interpolated across faces)
  std::vector<Rgb> vertex_colors;   ///< optional, one per vertex (e.g. labels), interpolated
  std::vector<Rgb> face_colors;     ///< optional, one per face
  Rgb color{190, 190, 200};         ///< used when none of the above is given
  bool wireframe = false;           ///< dark edges drawn over the faces
  /// Drawn over surfaces of the other items it coincides with (a blended
  /// patch lying on its base), by a small depth offset towards the camera.
  bool in_front = false;
};

/// Camera; see the header comment for the conventions.
struct View {
  /// Direction from the scene centre to the camera, degrees, z up:
  /// (cos el cos az, cos el sin az, sin el).
  double azimuth_deg = 30, elevation_deg = 25;
  bool automatic_framing = true;  ///< fit the scene's bounding box with `margin`
  double margin = 0.05;           ///< fraction of the image width/height left free on each side
  /// Used when !automatic_framing: the look-at point and the world size
  /// that fits the smaller image side (inside the margins).
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double extent = 1.0;
  bool perspective = false;  ///< pinhole camera (30° field of view) instead of orthographic
};

struct RenderOptions {
  int width = 800, height = 600;  ///< output size in pixels, each in [16, 16384]
  int supersample = 2;            ///< anti-aliasing factor per axis, in [1, 8]
  View view;
  std::string colormap = "viridis";  ///< also "magma", "coolwarm", "gray"
  /// Scalar range mapped to [0, 1]; NaN: from the data (all items).
  double scalar_min = std::numeric_limits<double>::quiet_NaN();
  double scalar_max = std::numeric_limits<double>::quiet_NaN();
  Rgb background{255, 255, 255};
  bool colorbar = false;  ///< a vertical colour bar at the right edge
  /// Light from the angle-weighted vertex normals interpolated across each
  /// face (smooth surfaces, no facets; long thin triangles do not band)
  /// instead of the face normals.
  bool smooth_shading = false;
};

/// Renders all items into one image (shared camera and z-buffer).
Image render(const std::vector<RenderItem>& items, const RenderOptions& options = {});

/// Colour map `name` ("viridis", "magma", "coolwarm", "gray") at t in [0,1]
/// (clamped; NaN → grey 128). InvalidInput for an unknown name.
Rgb colormap(const std::string& name, double t);

/// Distinct, deterministic colours per label: the same label always gets the
/// same colour; -1 (unlabelled) is grey (160,160,160). InvalidInput for a
/// label < -1.
std::vector<Rgb> label_colors(const std::vector<int>& labels);

/// Images side by side (panels of a figure), top-aligned; the area below a
/// shorter image is `background`. InvalidInput for an empty list or an empty
/// image.
Image hconcat(const std::vector<Image>& images, Rgb background = {255, 255, 255});
/// Images stacked top to bottom (centred, padded with `background`).
Image vconcat(const std::vector<Image>& images, Rgb background = {255, 255, 255});

/// Writes an 8-bit RGB PNG atomically (io/atomic_file.h); IoError on
/// failure, InvalidInput for an inconsistent image (size vs. buffer). The
/// bytes depend only on the image (no time stamp).
void write_png(const Image& image, const std::filesystem::path& path);

/// Reads a PNG as RGB8 (grey, palette and 16-bit files are converted by
/// libpng; an alpha channel is composited on black). IoError when missing,
/// not a readable PNG, or larger than 2^28 pixels.
Image read_png(const std::filesystem::path& path);

}  // namespace blend::io
