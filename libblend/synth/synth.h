#pragma once
// Synthetic test data (DESIGN.md §4): closed or simple base bodies and detail
// patches with their analytic ground truth.
//
// Everything here is deterministic: the only randomness comes from the
// explicit 64-bit `seed` of a patch, drawn through std::mt19937_64 (whose
// output sequence the C++ standard fixes) with uniform draws built from its
// bits — no std::*_distribution, whose results differ between standard
// libraries. Same options ⇒ bit-identical meshes on every platform whose libm
// agrees on sin/cos/exp.
//
// Units: every length option of a generator is absolute (the generators are
// where scale is defined; later stages express their lengths relative to the
// mesh). Angles are in degrees where the name says `_deg`.
//
// Orientation: triangles are counter-clockwise seen from outside — closed
// bodies have positive signed volume, flat patches and planes have normals
// along +z, curved patches have normals pointing away from the support's
// axis / centre.
//
// Errors: every function checks its options on entry and throws
// blend::InvalidInput with a message naming the offending option (resolution
// below its minimum or above its maximum, non-positive or non-finite length,
// a patch too large for its curved support, features that cannot be placed).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "libblend/core/mesh.h"

namespace blend::synth {

// ---------------------------------------------------------------------------
// Bases
// ---------------------------------------------------------------------------

/// Turbine-blade-like closed body: a NACA 4-digit airfoil section extruded
/// along +z, linearly tapered and twisted. Defaults give a NACA 4412 section.
struct BladeOptions {
  double max_camber = 0.04;      ///< NACA m, fraction of chord, in [0, 0.095]
  double camber_position = 0.4;  ///< NACA p, fraction of chord, in [0.05, 0.95] (ignored if m = 0)
  double thickness = 0.12;       ///< NACA t, fraction of chord, in (0, 0.4]
  double chord = 1.0;            ///< root chord length (absolute, > 0)
  double span = 3.0;             ///< blade length along +z (absolute, > 0)
  double twist_deg = 15.0;       ///< tip rotation about +z (CCW), linear in z, in [−360, 360]
  double taper = 0.7;            ///< tip chord / root chord, in (0, 10]
  /// Chord fraction of the point kept on the z axis (twist centre), in [−10, 10].
  double twist_axis = 0.25;
  int n_around = 96;  ///< vertices around each section: even, in [8, 100000]
  int n_span = 48;    ///< sections along the span, in [2, 100000]
};

/// Closed, manifold, genus-0 blade mesh (Euler characteristic 2, positive
/// signed volume).
///
/// Section k (k = 0 … n_span−1) lies in the plane z = span·k/(n_span−1) with
/// chord c_k = chord·(1 + (taper−1)·k/(n_span−1)) and is rotated about +z by
/// twist_deg·k/(n_span−1) around the z axis, on which its chord point
/// x = twist_axis·c_k sits (the unrotated chord runs from the leading edge at
/// x = −twist_axis·c_k to the trailing edge at x = (1−twist_axis)·c_k, y = 0).
///
/// Vertex layout: section k owns indices [k·n_around, (k+1)·n_around); with
/// N = n_around/2, local index 0 is the trailing-edge vertex, 1 … N−1 the upper
/// surface from the trailing edge towards the leading edge, N the leading-edge
/// vertex, N+1 … 2N−1 the lower surface back towards the trailing edge (the
/// section polygon is counter-clockwise seen from +z). Stations along the
/// chord use full cosine spacing x_i = (1 − cos(π i/N))/2, so vertices cluster
/// at the round leading edge (radius 1.1019·t²·c, times cos(atan(2m/p)) when
/// cambered) and at the trailing edge.
/// The thickness law uses the closed-trailing-edge coefficient −0.1036, so the
/// upper and lower surfaces meet at a single sharp trailing-edge vertex per
/// section (wedge angle ≈ 2·atan(1.211·t), 16° for t = 0.12).
///
/// The end caps (z = 0 and z = span) are triangulated without extra vertices
/// by a strip joining upper and lower stations of equal chord parameter (ear
/// clipping where a strongly cambered thick nose defeats the strip).
///
/// Throws InvalidInput on out-of-range options, and when the twist step per
/// section, twist_deg·π/180/(n_span−1), exceeds 2·thickness radians: the sides
/// of consecutive sections would fold through each other at the thin trailing
/// edge (the message names the n_span needed).
Mesh blade(const BladeOptions& options = {});

/// Circular cylinder around the z axis, z ∈ [0, height].
struct CylinderOptions {
  double radius = 1.0;  ///< absolute, > 0
  double height = 2.0;  ///< absolute, > 0
  int n_around = 64;    ///< vertices per ring, in [3, 1000000]
  int n_along = 32;     ///< rings along the axis (including both ends), in [2, 1000000]
  bool capped = false;  ///< false: open tube; true: closed by two fans to axis vertices
};

/// Open tube (two boundary loops, Euler characteristic 0, n_around·n_along
/// vertices, every vertex exactly at `radius` from the axis) or, when capped,
/// a closed genus-0 body with two extra cap-centre vertices on the axis
/// (indices n_around·n_along for z = 0 and n_around·n_along + 1 for z = height).
/// Ring j holds indices [j·n_around, (j+1)·n_around) at z = height·j/(n_along−1),
/// vertex i at angle 2π·i/n_around. Normals point away from the axis.
/// Throws InvalidInput on out-of-range options.
Mesh cylinder(const CylinderOptions& options = {});

/// Icosphere centred at the origin.
struct SphereOptions {
  double radius = 1.0;   ///< absolute, > 0
  int subdivisions = 3;  ///< 1:4 splits of the icosahedron, in [0, 10]
};

/// Closed genus-0 icosphere with 10·4^s + 2 vertices, all exactly at `radius`
/// from the origin (to rounding), outward normals. Area deficit relative to
/// 4πR² is ≈ 0.48% at s = 3 (7% at s = 1) and shrinks ~4× per subdivision.
/// Throws InvalidInput on out-of-range options.
Mesh sphere(const SphereOptions& options = {});

/// Flat rectangular grid in z = 0 centred at the origin.
struct PlaneOptions {
  double size_x = 1.0;  ///< absolute, > 0
  double size_y = 1.0;  ///< absolute, > 0
  int nx = 33;          ///< vertices along x, in [2, 100000]
  int ny = 33;          ///< vertices along y, in [2, 100000]
};

/// nx·ny vertices (index j·nx + i at x = −size_x/2 + size_x·i/(nx−1),
/// y = −size_y/2 + size_y·j/(ny−1)), 2(nx−1)(ny−1) triangles, normals +z.
/// Throws InvalidInput on out-of-range options.
Mesh plane(const PlaneOptions& options = {});

// ---------------------------------------------------------------------------
// Patches
// ---------------------------------------------------------------------------

enum class PatchShape { square, disk };
enum class SupportKind { flat, cylinder, sphere };
enum class FeatureKind { bump, scratch, cage, noise };

/// Options shared by every patch generator.
///
/// A patch is built in 2-D parameter coordinates (u, v) centred at (0, 0):
/// the square [−size/2, size/2]² or the disk of diameter `size`. The support
/// maps (u, v) to the smooth surface S(u, v) with unit normal n(u, v), and a
/// vertex of detail height h sits at p = S(u, v) + h·n(u, v):
///  * flat:     S = (u, v, 0), n = +z;
///  * cylinder: axis parallel to y through (0, 0, −R); the patch is wrapped
///    isometrically around it in u: S = (R sin(u/R), v, R cos(u/R) − R),
///    n = (sin(u/R), 0, cos(u/R)); requires an u-extent (`size`) < 2πR;
///  * sphere:   centre (0, 0, −R); (u, v) is the azimuthal-equidistant
///    (exponential-map) chart at the top point (0, 0, 0): the geodesic
///    distance from the top is |(u, v)|; requires the patch within a
///    hemisphere (max |(u, v)| ≤ πR/2).
/// Feature sizes and distances are measured in (u, v), i.e. along the
/// surface (exactly for flat/cylinder, radially for the sphere chart).
/// Every support point (cylinder) lies at distance R from the axis, and
/// every sphere support point at distance R from the centre.
///
/// Meshing: `square` is a resolution × resolution vertex grid (index
/// j·resolution + i at u_i = −size/2 + i·size/(resolution−1), v_j likewise),
/// each cell split along its (i,j)–(i+1,j+1) diagonal. `disk` is a
/// concentric-ring mesh: K = resolution/2 (integer division) rings of 6k
/// vertices at radius k·size/(2K) around a centre vertex (index 0), so
/// 1 + 3K(K+1) vertices and 2K + 1 vertices across the diameter (resolution
/// rounded up to odd); its triangles are nearly equilateral. Both are single-
/// boundary topological disks (Euler characteristic 1), manifold, with no
/// degenerate triangles.
struct PatchOptions {
  PatchShape shape = PatchShape::square;
  double size = 1.0;    ///< side (square) or diameter (disk), absolute, > 0
  int resolution = 65;  ///< vertices along a side / across the diameter, in [3, 10000]
  SupportKind support = SupportKind::flat;
  double support_radius = 2.0;  ///< R of the cylinder or sphere support (> 0; unused when flat)
  std::uint64_t seed = 1;       ///< feature placement / noise seed
  /// Ground-truth threshold: a bump/scratch vertex is a feature vertex when
  /// |height| > mask_fraction·|amplitude| (default 2%, in (0, 1)).
  double mask_fraction = 0.02;
};

/// Analytic description of one feature, in the support's (u, v) coordinates.
/// Fields that do not apply to a kind are 0.
struct Feature {
  FeatureKind kind = FeatureKind::bump;
  /// Bump / cage centre, scratch midpoint, (0, 0) for noise.
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  /// Signed peak height along the normal: bump amplitude, −depth for a
  /// scratch, +height for a cage, noise amplitude (bound on |height|).
  double amplitude = 0.0;
  double sigma = 0.0;  ///< Gaussian σ: bump radial profile, scratch cross-section (= width/4)
  /// Radius in (u, v) beyond which the feature contributes less than
  /// mask_fraction·|amplitude|: bump σ·sqrt(2 ln(1/mask_fraction)); scratch
  /// half-width of that band around its curve; cage half-diagonal; noise 0.
  double radius = 0.0;
  double width = 0.0;   ///< scratch width (4σ); cage footprint side along u
  double length = 0.0;  ///< scratch arc length; cage footprint side along v
  /// Scratch unit tangent at the midpoint; cage (1, 0).
  Eigen::Vector2d direction = Eigen::Vector2d::Zero();
  double bend = 0.0;  ///< scratch total turning angle in radians (CCW > 0); 0 = straight
  double fade = 0.0;  ///< scratch: fraction of the length over which depth fades in at each end
  // Noise only (fractal gradient noise, see noise_patch):
  double wavelength = 0.0;  ///< base-octave wavelength (absolute)
  int octaves = 0;
  double persistence = 0.0;
  double lacunarity = 0.0;
  std::uint64_t seed = 0;
};

/// Analytic height of one feature at parameter point uv (no boundary fade,
/// cage walls not included: a cage is `amplitude` on its closed footprint and
/// 0 elsewhere). Summing over a patch's features gives Patch::height at every
/// vertex except those in the noise fade band and, for snapped cages (vertical
/// walls), the footprint-border and wall vertices.
double feature_height(const Feature& feature, const Eigen::Vector2d& uv);

/// Support surface point S(u, v) and unit normal n(u, v) of a patch's
/// options (see PatchOptions). Does not validate the options.
Eigen::Vector3d support_point(const PatchOptions& options, const Eigen::Vector2d& uv);
Eigen::Vector3d support_normal(const PatchOptions& options, const Eigen::Vector2d& uv);

/// A generated patch and its ground truth. All per-vertex arrays have one
/// entry (row) per mesh vertex, in vertex-index order.
struct Patch {
  Mesh mesh;                               ///< p_i = support.row(i) + height[i]·normal.row(i)
  std::vector<std::uint8_t> feature_mask;  ///< 1 on a feature (rule per generator), else 0
  std::vector<int> feature_id;             ///< index into `features` where mask = 1, else −1
  std::vector<Feature> features;
  MatX3 support;               ///< smooth support S(u_i, v_i): the ideal thin plate
  MatX3 normal;                ///< unit support normal n(u_i, v_i)
  std::vector<double> height;  ///< signed detail height above the support
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> uv;  ///< parameter coords
};

/// Gaussian bumps h = A·exp(−d²/(2σ²)) (d = distance to the centre in (u, v)).
/// Centres are drawn uniformly from the patch shrunk by 3σ and rejected until
/// every pair is ≥ 6σ apart (disks of radius 3σ do not overlap). Mask:
/// |height| > mask_fraction·|amplitude|; feature_id: the bump contributing
/// most. The sampled maximum approaches |amplitude| as the grid spacing
/// shrinks relative to σ (vertices need not hit a centre exactly).
/// Throws InvalidInput if count bumps cannot be placed in 10000·count tries.
struct BumpOptions {
  PatchOptions patch{};
  int count = 3;            ///< in [0, 100000]
  double amplitude = 0.05;  ///< signed (negative = dents), finite, ≠ 0
  double sigma = 0.05;      ///< absolute, > 0
};
Patch bump_patch(const BumpOptions& options = {});

/// Narrow grooves (negative height) along straight segments or gentle
/// circular arcs of arc length `length`, random midpoint, direction and
/// turning angle in [−max_bend_deg, max_bend_deg]. Cross-section: Gaussian of
/// σ = width/4 in the distance to the curve; depth fades in smoothly
/// (smoothstep) over fade·length at both ends and is 0 beyond them. A scratch
/// is kept only if its curve stays ≥ width inside the patch and ≥ 2·width
/// from every earlier scratch. Mask: |height| > mask_fraction·depth.
/// Throws InvalidInput if the scratches cannot be placed in 10000·count tries.
struct ScratchOptions {
  PatchOptions patch{};
  int count = 2;               ///< in [0, 100000]
  double length = 0.5;         ///< arc length, absolute, > 0
  double width = 0.03;         ///< absolute, > 0
  double depth = 0.01;         ///< absolute, > 0 (height is −depth at the groove bottom)
  double max_bend_deg = 30.0;  ///< in [0, 90]; 0 = straight segments
  double fade = 0.2;           ///< fraction of length faded at each end, in (0, 0.5]
};
Patch scratch_patch(const ScratchOptions& options = {});

/// Extruded cubes ("cages"): axis-aligned square footprints of side `side`
/// raised by `height` along the support normal.
///
/// Square patch with vertical_walls (default): the footprint is snapped to
/// grid lines (side rounded to m ≥ 1 grid cells, Feature::width records the
/// snapped side) and the grid is cut along the footprint border and joined
/// by a vertical wall strip of L = max(1, round(height/spacing)) layers, so
/// the edges are truly sharp: the border's grid vertices stay on the support
/// (height 0), wall vertices are appended after the grid (indices ≥
/// resolution²) at heights height·l/L, l = 1 … L, and every vertex strictly
/// inside the footprint is lifted by exactly `height`. Wall triangles are
/// non-degenerate in 3-D but vertical (zero area in (u, v)).
/// Otherwise (disk shape, or vertical_walls = false): vertices inside the
/// closed footprint are lifted by `height`, the rest stay at 0, so walls
/// slope across one ring of triangles: steepness is limited by resolution.
///
/// Footprints are placed uniformly, ≥ 2 grid cells (or 2·spacing) from the
/// boundary and from each other. Mask: vertices on the closed footprint
/// (including the border and wall vertices); height is exactly `height` on
/// the footprint interior. Throws InvalidInput if side < grid spacing (snapped
/// mode) or the cages cannot be placed.
struct CageOptions {
  PatchOptions patch{};
  int count = 2;               ///< in [0, 100000]
  double side = 0.2;           ///< footprint side, absolute, > 0
  double height = 0.05;        ///< extrusion, absolute, > 0
  bool vertical_walls = true;  ///< square shape only; see above
};
Patch cage_patch(const CageOptions& options = {});

/// Fractal 2-D gradient (Perlin) noise over the whole patch:
/// h = amplitude·Σ_k w_k·g_k(u, v) / Σ_k w_k, w_k = persistence^k, octave k
/// of wavelength wavelength/lacunarity^k with its own seeded lattice hash; each
/// g_k ∈ [−1, 1], so |h| ≤ amplitude. Near the boundary the noise is faded:
/// with d the distance to the boundary, h = 0 for d ≤ band and h is multiplied
/// by smoothstep((d − band)/band) for band < d < 2·band. Mask: d > band (the
/// faded and full-noise region), so the outer band is exactly the support
/// (segmentation of noise is poor anyway, paper §5).
struct NoiseOptions {
  PatchOptions patch{};
  double amplitude = 0.01;   ///< finite, > 0
  double wavelength = 0.2;   ///< base-octave wavelength, absolute, > 0
  int octaves = 4;           ///< in [1, 16]
  double persistence = 0.5;  ///< amplitude ratio between octaves, in (0, 1]
  double lacunarity = 2.0;   ///< frequency ratio between octaves, in [1, 8]
  double band = 0.05;        ///< boundary band, absolute, ≥ 0, < size/4
};
Patch noise_patch(const NoiseOptions& options = {});

}  // namespace blend::synth
