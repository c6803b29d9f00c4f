// Synthetic patches with ground truth: bump, scratch, cage, noise (synth.h).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "libblend/synth/checks.h"
#include "libblend/synth/synth.h"

namespace blend::synth {
using namespace detail;
namespace {

// ---- deterministic randomness ------------------------------------------------

/// Uniform draws from the exact bits of std::mt19937_64 (portable, unlike
/// std::uniform_real_distribution).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi] (hi ≥ lo).
  long long integer(long long lo, long long hi) {
    const auto span = static_cast<std::uint64_t>(hi - lo) + 1;
    // Rejection sampling: exact and portable.
    const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                                std::numeric_limits<std::uint64_t>::max() % span;
    std::uint64_t x;
    do {
      x = engine_();
    } while (x >= limit);
    return lo + static_cast<long long>(x % span);
  }

 private:
  std::mt19937_64 engine_;
};

std::uint64_t mix64(std::uint64_t z) {  // splitmix64 finalizer
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double smoothstep01(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// ---- gradient noise --------------------------------------------------------

double quintic(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

/// 2-D Perlin gradient noise scaled to [−1, 1] (unit gradients bound the raw
/// value by √2/2).
double perlin(double x, double y, std::uint64_t seed) {
  static const double s = std::sqrt(0.5);
  static const std::array<std::array<double, 2>, 8> grads = {
      {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {s, s}, {-s, s}, {s, -s}, {-s, -s}}};
  const double fx0 = std::floor(x), fy0 = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx0), iy = static_cast<std::int64_t>(fy0);
  const double dx = x - fx0, dy = y - fy0;
  auto dot = [&](std::int64_t cx, std::int64_t cy, double px, double py) {
    std::uint64_t h = mix64(seed ^ (static_cast<std::uint64_t>(cx) * 0x9E3779B97F4A7C15ull));
    h = mix64(h ^ (static_cast<std::uint64_t>(cy) * 0xC2B2AE3D27D4EB4Full));
    const auto& g = grads[h >> 61];
    return g[0] * px + g[1] * py;
  };
  const double n00 = dot(ix, iy, dx, dy);
  const double n10 = dot(ix + 1, iy, dx - 1.0, dy);
  const double n01 = dot(ix, iy + 1, dx, dy - 1.0);
  const double n11 = dot(ix + 1, iy + 1, dx - 1.0, dy - 1.0);
  const double wx = quintic(dx), wy = quintic(dy);
  const double a = n00 + wx * (n10 - n00);
  const double b = n01 + wx * (n11 - n01);
  return std::clamp(std::sqrt(2.0) * (a + wy * (b - a)), -1.0, 1.0);
}

double fbm(const Feature& f, const Eigen::Vector2d& uv) {
  double sum = 0.0, wsum = 0.0, w = 1.0, freq = 1.0 / f.wavelength;
  for (int k = 0; k < f.octaves; ++k) {
    const std::uint64_t sk =
        mix64(f.seed + 0x632BE59BD9B4E019ull * static_cast<std::uint64_t>(k + 1));
    // A per-octave lattice offset, so lattice zeros of the octaves do not line up.
    const double ox = static_cast<double>(mix64(sk ^ 1) >> 11) * 0x1.0p-53 * 64.0;
    const double oy = static_cast<double>(mix64(sk ^ 2) >> 11) * 0x1.0p-53 * 64.0;
    sum += w * perlin(uv.x() * freq + ox, uv.y() * freq + oy, sk);
    wsum += w;
    w *= f.persistence;
    freq *= f.lacunarity;
  }
  return f.amplitude * sum / wsum;
}

// ---- scratch geometry ------------------------------------------------------

/// Arc parameter s ∈ ℝ (0 at the midpoint) of the closest curve point and the
/// distance to the (extended) curve, in the scratch's local frame.
std::pair<double, double> scratch_coords(const Feature& f, const Eigen::Vector2d& uv) {
  const Eigen::Vector2d t = f.direction;
  const Eigen::Vector2d n(-t.y(), t.x());
  const Eigen::Vector2d q = uv - f.center;
  const double x = q.dot(t), y = q.dot(n);
  const double kappa = f.bend / f.length;
  if (std::abs(kappa) * f.length < 1e-12) return {x, std::abs(y)};
  const double rho = 1.0 / std::abs(kappa);
  const double yy = kappa > 0 ? y : -y;
  const double psi = std::atan2(x, rho - yy);
  return {rho * psi, std::abs(std::hypot(x, rho - yy) - rho)};
}

Eigen::Vector2d scratch_point(const Feature& f, double s) {
  const Eigen::Vector2d t = f.direction;
  const Eigen::Vector2d n(-t.y(), t.x());
  const double kappa = f.bend / f.length;
  double x = s, y = 0.0;
  if (std::abs(kappa) * f.length >= 1e-12) {
    x = std::sin(kappa * s) / kappa;
    y = (1.0 - std::cos(kappa * s)) / kappa;
  }
  return f.center + x * t + y * n;
}

// ---- patch domains ---------------------------------------------------------

struct Domain {
  std::vector<Eigen::Vector2d> uv;
  std::vector<std::array<int, 3>> tris;
  double spacing = 0.0;  // grid spacing / ring spacing
};

double half_extent(const PatchOptions& o) { return 0.5 * o.size; }

/// Distance from uv to the patch boundary (≥ 0 inside).
double boundary_distance(const PatchOptions& o, const Eigen::Vector2d& uv) {
  if (o.shape == PatchShape::square) {
    return half_extent(o) - std::max(std::abs(uv.x()), std::abs(uv.y()));
  }
  return half_extent(o) - uv.norm();
}

void validate_patch(const std::string& where, const PatchOptions& o) {
  if (o.shape != PatchShape::square && o.shape != PatchShape::disk) {
    fail(where, "patch.shape is not a PatchShape value");
  }
  if (o.support != SupportKind::flat && o.support != SupportKind::cylinder &&
      o.support != SupportKind::sphere) {
    fail(where, "patch.support is not a SupportKind value");
  }
  require_positive(where, "patch.size", o.size);
  require_int(where, "patch.resolution", o.resolution, 3, 10000);
  if (!(o.mask_fraction > 0.0 && o.mask_fraction < 1.0)) {
    fail(where, "patch.mask_fraction must be in (0, 1), got " + fmt(o.mask_fraction));
  }
  if (o.support == SupportKind::flat) return;
  require_positive(where, "patch.support_radius", o.support_radius);
  const double R = o.support_radius;
  if (o.support == SupportKind::cylinder && !(o.size < 2.0 * kPi * R)) {
    fail(where, "patch.size " + fmt(o.size) + " must be < 2π·support_radius = " +
                    fmt(2.0 * kPi * R) + " to wrap around the cylinder without overlap");
  }
  if (o.support == SupportKind::sphere) {
    const double reach = o.shape == PatchShape::square ? o.size / std::sqrt(2.0) : 0.5 * o.size;
    if (!(reach <= 0.5 * kPi * R)) {
      fail(where, "patch reaches geodesic radius " + fmt(reach) +
                      " but must stay within a hemisphere (≤ π·support_radius/2 = " +
                      fmt(0.5 * kPi * R) + ")");
    }
  }
}

Domain square_domain(const PatchOptions& o) {
  const int n = o.resolution;
  Domain d;
  d.spacing = o.size / (n - 1);
  d.uv.resize(static_cast<size_t>(n) * n);
  const double h0 = half_extent(o);
  auto coord = [&](int i) {
    if (i == 0) return -h0;
    if (i == n - 1) return h0;
    return -h0 + o.size * i / (n - 1);
  };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) d.uv[static_cast<size_t>(j) * n + i] = {coord(i), coord(j)};
  d.tris.reserve(2 * static_cast<size_t>(n - 1) * (n - 1));
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n, e = c + 1;
      d.tris.push_back({a, b, e});
      d.tris.push_back({a, e, c});
    }
  return d;
}

/// Concentric rings: centre vertex, ring k (1..K) of 6k vertices at radius
/// k·r/K; consecutive rings are zipped by exact (integer) angle order.
Domain disk_domain(const PatchOptions& o) {
  const int K = o.resolution / 2;
  const double r = half_extent(o);
  Domain d;
  d.spacing = r / K;
  d.uv.reserve(1 + 3 * static_cast<size_t>(K) * (K + 1));
  d.uv.push_back({0.0, 0.0});
  std::vector<int> start(K + 1, 0);
  for (int k = 1; k <= K; ++k) {
    start[k] = static_cast<int>(d.uv.size());
    const int nk = 6 * k;
    const double rk = k == K ? r : r * k / K;
    for (int j = 0; j < nk; ++j) {
      const double a = 2.0 * kPi * j / nk;
      d.uv.push_back({rk * std::cos(a), rk * std::sin(a)});
    }
  }
  for (int j = 0; j < 6; ++j) d.tris.push_back({0, start[1] + j, start[1] + (j + 1) % 6});
  for (int k = 2; k <= K; ++k) {
    const long long n_in = 6 * (k - 1), n_out = 6 * k;
    long long a = 0, b = 0;
    auto in = [&](long long i) { return start[k - 1] + static_cast<int>(i % n_in); };
    auto out = [&](long long i) { return start[k] + static_cast<int>(i % n_out); };
    while (a < n_in || b < n_out) {
      // Advance on the ring whose next vertex has the smaller angle; angles
      // 2π(a+1)/n_in vs 2π(b+1)/n_out compared exactly in integers.
      const bool advance_out = a == n_in || (b < n_out && (b + 1) * n_in <= (a + 1) * n_out);
      if (advance_out) {
        d.tris.push_back({in(a), out(b), out(b + 1)});
        ++b;
      } else {
        d.tris.push_back({in(a), out(b), in(a + 1)});
        ++a;
      }
    }
  }
  return d;
}

Domain make_domain(const PatchOptions& o) {
  return o.shape == PatchShape::square ? square_domain(o) : disk_domain(o);
}

/// Builds the patch mesh and ground truth from the domain and per-vertex
/// heights / mask / ids (all already sized to the domain's vertex count).
Patch finish_patch(const std::string& where, const PatchOptions& o, const Domain& d,
                   std::vector<double> height, std::vector<std::uint8_t> mask, std::vector<int> id,
                   std::vector<Feature> features) {
  const auto n = static_cast<Eigen::Index>(d.uv.size());
  Patch p;
  p.uv.resize(n, 2);
  p.support.resize(n, 3);
  p.normal.resize(n, 3);
  MatX3 V(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector2d& uv = d.uv[static_cast<size_t>(i)];
    const double h = height[static_cast<size_t>(i)];
    if (!std::isfinite(h)) fail(where, "non-finite detail height (check the options)");
    if (o.support != SupportKind::flat && !(h > -o.support_radius)) {
      fail(where, "detail height " + fmt(h) + " reaches through the support of radius " +
                      fmt(o.support_radius));
    }
    p.uv.row(i) = uv.transpose();
    const Eigen::Vector3d s = support_point(o, uv), nn = support_normal(o, uv);
    p.support.row(i) = s.transpose();
    p.normal.row(i) = nn.transpose();
    V.row(i) = (s + h * nn).transpose();
  }
  MatX3i F(static_cast<Eigen::Index>(d.tris.size()), 3);
  for (size_t f = 0; f < d.tris.size(); ++f) {
    F.row(static_cast<Eigen::Index>(f)) << d.tris[f][0], d.tris[f][1], d.tris[f][2];
  }
  p.mesh = make_mesh(V, F);
  p.height = std::move(height);
  p.feature_mask = std::move(mask);
  p.feature_id = std::move(id);
  p.features = std::move(features);
  return p;
}

/// Heights, mask (|h| > frac·|amp|) and ids (strongest contribution) for
/// analytic features that do not change the connectivity.
Patch analytic_patch(const std::string& where, const PatchOptions& o, const Domain& d,
                     std::vector<Feature> features, double mask_level) {
  const size_t n = d.uv.size();
  std::vector<double> height(n, 0.0);
  std::vector<std::uint8_t> mask(n, 0);
  std::vector<int> id(n, -1);
  for (size_t i = 0; i < n; ++i) {
    double best = 0.0;
    int best_id = -1;
    for (size_t k = 0; k < features.size(); ++k) {
      const double hk = feature_height(features[k], d.uv[i]);
      height[i] += hk;
      if (std::abs(hk) > best) {
        best = std::abs(hk);
        best_id = static_cast<int>(k);
      }
    }
    if (std::abs(height[i]) > mask_level) {
      mask[i] = 1;
      id[i] = best_id;
    }
  }
  return finish_patch(where, o, d, std::move(height), std::move(mask), std::move(id),
                      std::move(features));
}

void require_count(const std::string& where, int count) {
  require_int(where, "count", count, 0, 100000);
}

[[noreturn]] void placement_failure(const std::string& where, int placed, int count,
                                    const std::string& hint) {
  throw InvalidInput(where + ": placed only " + std::to_string(placed) + " of " +
                     std::to_string(count) + " features without overlap; " + hint);
}

/// Uniform point of the patch shrunk by `margin` (caller guarantees margin <
/// half extent).
Eigen::Vector2d random_point(Rng& rng, const PatchOptions& o, double margin) {
  const double r = half_extent(o) - margin;
  if (o.shape == PatchShape::square) return {rng.uniform(-r, r), rng.uniform(-r, r)};
  for (;;) {  // rejection from the bounding square: exact uniform on the disk
    const Eigen::Vector2d q(rng.uniform(-r, r), rng.uniform(-r, r));
    if (q.squaredNorm() <= r * r) return q;
  }
}

}  // namespace

Eigen::Vector3d support_point(const PatchOptions& o, const Eigen::Vector2d& uv) {
  const double R = o.support_radius;
  switch (o.support) {
    case SupportKind::cylinder: {
      const double a = uv.x() / R;
      return {R * std::sin(a), uv.y(), R * std::cos(a) - R};
    }
    case SupportKind::sphere:
      return R * support_normal(o, uv) - Eigen::Vector3d(0.0, 0.0, R);
    case SupportKind::flat:
    default:
      return {uv.x(), uv.y(), 0.0};
  }
}

Eigen::Vector3d support_normal(const PatchOptions& o, const Eigen::Vector2d& uv) {
  const double R = o.support_radius;
  switch (o.support) {
    case SupportKind::cylinder: {
      const double a = uv.x() / R;
      return {std::sin(a), 0.0, std::cos(a)};
    }
    case SupportKind::sphere: {
      const double r = uv.norm();
      if (r == 0.0) return {0.0, 0.0, 1.0};
      const double phi = r / R, s = std::sin(phi) / r;
      return {s * uv.x(), s * uv.y(), std::cos(phi)};
    }
    case SupportKind::flat:
    default:
      return {0.0, 0.0, 1.0};
  }
}

double feature_height(const Feature& f, const Eigen::Vector2d& uv) {
  switch (f.kind) {
    case FeatureKind::bump:
      return f.amplitude * std::exp(-(uv - f.center).squaredNorm() / (2.0 * f.sigma * f.sigma));
    case FeatureKind::scratch: {
      const auto [s, d] = scratch_coords(f, uv);
      const double half = 0.5 * f.length;
      if (std::abs(s) >= half) return 0.0;
      const double w = smoothstep01((half - std::abs(s)) / (f.fade * f.length));
      return f.amplitude * w * std::exp(-d * d / (2.0 * f.sigma * f.sigma));
    }
    case FeatureKind::cage: {
      const double tol = 1e-9 * std::max(f.width, f.length);
      const bool inside = std::abs(uv.x() - f.center.x()) <= 0.5 * f.width + tol &&
                          std::abs(uv.y() - f.center.y()) <= 0.5 * f.length + tol;
      return inside ? f.amplitude : 0.0;
    }
    case FeatureKind::noise:
      return fbm(f, uv);
  }
  return 0.0;
}

Patch bump_patch(const BumpOptions& o) {
  const std::string where = "synth::bump_patch";
  validate_patch(where, o.patch);
  require_count(where, o.count);
  if (!std::isfinite(o.amplitude) || o.amplitude == 0.0) {
    fail(where, "amplitude must be finite and non-zero, got " + fmt(o.amplitude));
  }
  require_positive(where, "sigma", o.sigma);
  const double margin = 3.0 * o.sigma;
  if (o.count > 0 && !(margin < half_extent(o.patch))) {
    fail(where, "sigma " + fmt(o.sigma) +
                    " too large: a bump needs 3·sigma < size/2 = " + fmt(half_extent(o.patch)));
  }
  Rng rng(o.patch.seed);
  std::vector<Feature> features;
  const double sep2 = (6.0 * o.sigma) * (6.0 * o.sigma);
  const long long tries = 10000LL * o.count;
  for (long long t = 0; t < tries && static_cast<int>(features.size()) < o.count; ++t) {
    const Eigen::Vector2d c = random_point(rng, o.patch, margin);
    bool ok = true;
    for (const auto& f : features) ok = ok && (f.center - c).squaredNorm() >= sep2;
    if (!ok) continue;
    Feature f;
    f.kind = FeatureKind::bump;
    f.center = c;
    f.amplitude = o.amplitude;
    f.sigma = o.sigma;
    f.radius = o.sigma * std::sqrt(2.0 * std::log(1.0 / o.patch.mask_fraction));
    features.push_back(f);
  }
  if (static_cast<int>(features.size()) < o.count) {
    placement_failure(where, static_cast<int>(features.size()), o.count,
                      "reduce count or sigma, or enlarge the patch");
  }
  const Domain d = make_domain(o.patch);
  return analytic_patch(where, o.patch, d, std::move(features),
                        o.patch.mask_fraction * std::abs(o.amplitude));
}

Patch scratch_patch(const ScratchOptions& o) {
  const std::string where = "synth::scratch_patch";
  validate_patch(where, o.patch);
  require_count(where, o.count);
  require_positive(where, "length", o.length);
  require_positive(where, "width", o.width);
  require_positive(where, "depth", o.depth);
  require_in(where, "max_bend_deg", o.max_bend_deg, 0.0, 90.0);
  require_in(where, "fade", o.fade, 0.0, 0.5);
  if (!(o.fade > 0.0)) fail(where, "fade must be > 0, got " + fmt(o.fade));
  const double margin = o.width;
  if (o.count > 0 && !(margin < half_extent(o.patch))) {
    fail(where, "width " + fmt(o.width) + " must be < size/2 = " + fmt(half_extent(o.patch)));
  }
  constexpr int kSamples = 64;
  Rng rng(o.patch.seed);
  std::vector<Feature> features;
  std::vector<std::vector<Eigen::Vector2d>> samples;
  const double sep2 = (2.0 * o.width) * (2.0 * o.width);
  const long long tries = 10000LL * o.count;
  for (long long t = 0; t < tries && static_cast<int>(features.size()) < o.count; ++t) {
    Feature f;
    f.kind = FeatureKind::scratch;
    f.center = random_point(rng, o.patch, margin);
    const double a = rng.uniform(0.0, 2.0 * kPi);
    f.direction = {std::cos(a), std::sin(a)};
    f.bend = rng.uniform(-1.0, 1.0) * o.max_bend_deg * kPi / 180.0;
    f.length = o.length;
    f.width = o.width;
    f.sigma = 0.25 * o.width;
    f.amplitude = -o.depth;
    f.fade = o.fade;
    f.radius = f.sigma * std::sqrt(2.0 * std::log(1.0 / o.patch.mask_fraction));
    std::vector<Eigen::Vector2d> pts;
    bool ok = true;
    for (int k = 0; k <= kSamples && ok; ++k) {
      const Eigen::Vector2d q =
          scratch_point(f, o.length * (static_cast<double>(k) / kSamples - 0.5));
      ok = boundary_distance(o.patch, q) >= margin;
      for (const auto& other : samples)
        for (const auto& r : other) ok = ok && (q - r).squaredNorm() >= sep2;
      pts.push_back(q);
    }
    if (!ok) continue;
    features.push_back(f);
    samples.push_back(std::move(pts));
  }
  if (static_cast<int>(features.size()) < o.count) {
    placement_failure(where, static_cast<int>(features.size()), o.count,
                      "reduce count, length or width, or enlarge the patch");
  }
  const Domain d = make_domain(o.patch);
  return analytic_patch(where, o.patch, d, std::move(features), o.patch.mask_fraction * o.depth);
}

Patch cage_patch(const CageOptions& o) {
  const std::string where = "synth::cage_patch";
  validate_patch(where, o.patch);
  require_count(where, o.count);
  require_positive(where, "side", o.side);
  require_positive(where, "height", o.height);
  Rng rng(o.patch.seed);
  Domain d = make_domain(o.patch);
  const double h = d.spacing;
  const long long tries = 10000LL * o.count;
  std::vector<Feature> features;
  auto make_feature = [&](const Eigen::Vector2d& c, double side) {
    Feature f;
    f.kind = FeatureKind::cage;
    f.center = c;
    f.amplitude = o.height;
    f.width = f.length = side;
    f.direction = {1.0, 0.0};
    f.radius = side / std::sqrt(2.0);
    return f;
  };

  if (o.patch.shape == PatchShape::square && o.vertical_walls) {
    // Snapped footprints [i0, i0+m] × [j0, j0+m] in grid indices.
    const int n = o.patch.resolution;
    const double ratio = o.side / h;
    const long long m = std::llround(ratio);
    if (m < 1) {
      fail(where, "side " + fmt(o.side) + " is below the grid spacing " + fmt(h) +
                      "; raise patch.resolution");
    }
    const long long lo = 2, hi = n - 1 - 2 - m;
    if (o.count > 0 && hi < lo) {
      fail(where, "a cage of " + std::to_string(m) + " cells does not fit a " +
                      std::to_string(n - 1) + "-cell patch with a 2-cell margin");
    }
    std::vector<std::array<long long, 2>> corner;
    for (long long t = 0; t < tries && static_cast<int>(corner.size()) < o.count; ++t) {
      const long long i0 = rng.integer(lo, hi), j0 = rng.integer(lo, hi);
      bool ok = true;
      for (const auto& c : corner) {
        const bool apart =
            i0 >= c[0] + m + 2 || c[0] >= i0 + m + 2 || j0 >= c[1] + m + 2 || c[1] >= j0 + m + 2;
        ok = ok && apart;
      }
      if (ok) corner.push_back({i0, j0});
    }
    if (static_cast<int>(corner.size()) < o.count) {
      placement_failure(where, static_cast<int>(corner.size()), o.count,
                        "reduce count or side, or enlarge the patch");
    }
    const long long L = std::max(1LL, std::llround(o.height / h));
    require_vertex_count(where, static_cast<long long>(n) * n + 4LL * m * L * o.count);
    const size_t n_grid = d.uv.size();
    std::vector<int> cell_cage(static_cast<size_t>(n - 1) * (n - 1), -1);
    std::vector<int> top_of(n_grid, -1);  // grid border vertex → its top copy
    std::vector<double> height(n_grid, 0.0);
    std::vector<std::uint8_t> mask(n_grid, 0);
    std::vector<int> id(n_grid, -1);
    std::vector<std::array<int, 3>> walls;
    auto gid = [&](long long i, long long j) { return static_cast<int>(j * n + i); };
    for (size_t k = 0; k < corner.size(); ++k) {
      const long long i0 = corner[k][0], j0 = corner[k][1], i1 = i0 + m, j1 = j0 + m;
      const Eigen::Vector2d c =
          0.5 * (d.uv[static_cast<size_t>(gid(i0, j0))] + d.uv[static_cast<size_t>(gid(i1, j1))]);
      const double side =
          d.uv[static_cast<size_t>(gid(i1, j0))].x() - d.uv[static_cast<size_t>(gid(i0, j0))].x();
      features.push_back(make_feature(c, side));
      for (long long j = j0; j < j1; ++j)
        for (long long i = i0; i < i1; ++i)
          cell_cage[static_cast<size_t>(j * (n - 1) + i)] = static_cast<int>(k);
      for (long long j = j0; j <= j1; ++j)
        for (long long i = i0; i <= i1; ++i) {
          const auto v = static_cast<size_t>(gid(i, j));
          mask[v] = 1;
          id[v] = static_cast<int>(k);
          const bool border = i == i0 || i == i1 || j == j0 || j == j1;
          height[v] = border ? 0.0 : o.height;
        }
      // Border loop, counter-clockwise (footprint on the left).
      std::vector<int> loop;
      for (long long i = i0; i < i1; ++i) loop.push_back(gid(i, j0));
      for (long long j = j0; j < j1; ++j) loop.push_back(gid(i1, j));
      for (long long i = i1; i > i0; --i) loop.push_back(gid(i, j1));
      for (long long j = j1; j > j0; --j) loop.push_back(gid(i0, j));
      // layer[q][l]: vertex of loop position q at wall layer l (0 = ground).
      std::vector<std::vector<int>> layer(loop.size(),
                                          std::vector<int>(static_cast<size_t>(L) + 1));
      for (size_t q = 0; q < loop.size(); ++q) {
        layer[q][0] = loop[q];
        for (long long l = 1; l <= L; ++l) {
          layer[q][static_cast<size_t>(l)] = static_cast<int>(d.uv.size());
          d.uv.push_back(d.uv[static_cast<size_t>(loop[q])]);
          height.push_back(l == L ? o.height
                                  : o.height * static_cast<double>(l) / static_cast<double>(L));
          mask.push_back(1);
          id.push_back(static_cast<int>(k));
        }
        top_of[static_cast<size_t>(loop[q])] = layer[q][static_cast<size_t>(L)];
      }
      for (size_t q = 0; q < loop.size(); ++q) {
        const auto& A = layer[q];
        const auto& B = layer[(q + 1) % loop.size()];
        for (size_t l = 0; l < static_cast<size_t>(L); ++l) {
          walls.push_back({A[l], B[l], B[l + 1]});
          walls.push_back({A[l], B[l + 1], A[l + 1]});
        }
      }
    }
    // Cells inside a footprint use the top copies of its border vertices.
    for (size_t f = 0; f < d.tris.size(); ++f) {
      const size_t cell = f / 2;
      if (cell_cage[cell] < 0) continue;
      for (int& v : d.tris[f]) {
        if (top_of[static_cast<size_t>(v)] >= 0) v = top_of[static_cast<size_t>(v)];
      }
    }
    d.tris.insert(d.tris.end(), walls.begin(), walls.end());
    return finish_patch(where, o.patch, d, std::move(height), std::move(mask), std::move(id),
                        std::move(features));
  }

  // Lifted footprints (disk shape or vertical_walls = false).
  const double half = 0.5 * o.side;
  const double margin =
      (o.patch.shape == PatchShape::square ? half : half * std::sqrt(2.0)) + 2.0 * h;
  if (o.count > 0 && !(margin < half_extent(o.patch))) {
    fail(where,
         "a cage of side " + fmt(o.side) + " does not fit the patch with a 2-spacing margin");
  }
  for (long long t = 0; t < tries && static_cast<int>(features.size()) < o.count; ++t) {
    const Eigen::Vector2d c = random_point(rng, o.patch, margin);
    bool ok = true;
    for (const auto& f : features) {
      const Eigen::Vector2d g = (f.center - c).cwiseAbs();
      ok = ok && (g.x() >= o.side + 2.0 * h || g.y() >= o.side + 2.0 * h);
    }
    if (ok) features.push_back(make_feature(c, o.side));
  }
  if (static_cast<int>(features.size()) < o.count) {
    placement_failure(where, static_cast<int>(features.size()), o.count,
                      "reduce count or side, or enlarge the patch");
  }
  const size_t n = d.uv.size();
  std::vector<double> height(n, 0.0);
  std::vector<std::uint8_t> mask(n, 0);
  std::vector<int> id(n, -1);
  for (size_t i = 0; i < n; ++i)
    for (size_t k = 0; k < features.size(); ++k)
      if (feature_height(features[k], d.uv[i]) != 0.0) {
        height[i] = o.height;
        mask[i] = 1;
        id[i] = static_cast<int>(k);
      }
  return finish_patch(where, o.patch, d, std::move(height), std::move(mask), std::move(id),
                      std::move(features));
}

Patch noise_patch(const NoiseOptions& o) {
  const std::string where = "synth::noise_patch";
  validate_patch(where, o.patch);
  require_positive(where, "amplitude", o.amplitude);
  require_positive(where, "wavelength", o.wavelength);
  require_int(where, "octaves", o.octaves, 1, 16);
  require_in(where, "persistence", o.persistence, 0.0, 1.0);
  if (!(o.persistence > 0.0)) fail(where, "persistence must be > 0, got " + fmt(o.persistence));
  require_in(where, "lacunarity", o.lacunarity, 1.0, 8.0);
  require_in(where, "band", o.band, 0.0, std::numeric_limits<double>::max());
  if (!(o.band < 0.25 * o.patch.size)) {
    fail(where, "band " + fmt(o.band) + " must be < size/4 = " + fmt(0.25 * o.patch.size));
  }
  Feature f;
  f.kind = FeatureKind::noise;
  f.amplitude = o.amplitude;
  f.wavelength = o.wavelength;
  f.octaves = o.octaves;
  f.persistence = o.persistence;
  f.lacunarity = o.lacunarity;
  f.seed = o.patch.seed;
  const Domain d = make_domain(o.patch);
  const size_t n = d.uv.size();
  std::vector<double> height(n, 0.0);
  std::vector<std::uint8_t> mask(n, 0);
  std::vector<int> id(n, -1);
  for (size_t i = 0; i < n; ++i) {
    double w = 1.0;
    if (o.band > 0.0) {
      const double dist = boundary_distance(o.patch, d.uv[i]);
      if (dist <= o.band) continue;
      w = smoothstep01((dist - o.band) / o.band);
    }
    height[i] = w * feature_height(f, d.uv[i]);
    mask[i] = 1;
    id[i] = 0;
  }
  return finish_patch(where, o.patch, d, std::move(height), std::move(mask), std::move(id), {f});
}

}  // namespace blend::synth
