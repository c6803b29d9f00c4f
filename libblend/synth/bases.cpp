// Synthetic bases: blade, cylinder, sphere, plane (synth.h).
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "libblend/synth/checks.h"
#include "libblend/synth/synth.h"

namespace blend::synth {
using namespace detail;
namespace {

/// Ear clipping of a simple counter-clockwise polygon (O(n²) typical); empty
/// if no ear is found (the polygon is not simple).
std::vector<std::array<int, 3>> ear_clip(const std::vector<Eigen::Vector2d>& P) {
  const int n = static_cast<int>(P.size());
  std::vector<int> prev(n), next(n);
  for (int i = 0; i < n; ++i) {
    prev[i] = (i + n - 1) % n;
    next[i] = (i + 1) % n;
  }
  auto cross = [&](int a, int b, int c) {
    const Eigen::Vector2d u = P[b] - P[a], w = P[c] - P[a];
    return u.x() * w.y() - u.y() * w.x();
  };
  auto is_ear = [&](int b) {
    const int a = prev[b], c = next[b];
    if (!(cross(a, b, c) > 0.0)) return false;
    for (int q = next[c]; q != a; q = next[q]) {
      if (P[q] == P[a] || P[q] == P[b] || P[q] == P[c]) continue;
      if (cross(a, b, q) >= 0.0 && cross(b, c, q) >= 0.0 && cross(c, a, q) >= 0.0) return false;
    }
    return true;
  };
  std::vector<std::array<int, 3>> out;
  int remaining = n, cur = 0, misses = 0;
  while (remaining > 3) {
    if (is_ear(cur)) {
      out.push_back({prev[cur], cur, next[cur]});
      next[prev[cur]] = next[cur];
      prev[next[cur]] = prev[cur];
      cur = prev[cur];
      --remaining;
      misses = 0;
    } else {
      cur = next[cur];
      if (++misses > remaining) return {};
    }
  }
  if (!(cross(prev[cur], cur, next[cur]) > 0.0)) return {};
  out.push_back({prev[cur], cur, next[cur]});
  return out;
}

}  // namespace

Mesh blade(const BladeOptions& o) {
  const std::string where = "synth::blade";
  require_in(where, "max_camber", o.max_camber, 0.0, 0.095);
  if (o.max_camber > 0.0) require_in(where, "camber_position", o.camber_position, 0.05, 0.95);
  require_in(where, "thickness", o.thickness, 0.0, 0.4);
  if (!(o.thickness > 0.0)) fail(where, "thickness must be > 0, got " + fmt(o.thickness));
  require_positive(where, "chord", o.chord);
  require_positive(where, "span", o.span);
  require_in(where, "twist_deg", o.twist_deg, -360.0, 360.0);
  require_in(where, "taper", o.taper, 0.0, 10.0);
  if (!(o.taper > 0.0)) fail(where, "taper must be > 0, got " + fmt(o.taper));
  require_in(where, "twist_axis", o.twist_axis, -10.0, 10.0);
  require_int(where, "n_around", o.n_around, 8, 100000);
  if (o.n_around % 2 != 0) {
    fail(where, "n_around must be even (one leading- and one trailing-edge vertex), got " +
                    std::to_string(o.n_around));
  }
  require_int(where, "n_span", o.n_span, 2, 100000);
  require_vertex_count(where, static_cast<long long>(o.n_around) * o.n_span);
  {
    // Seen along a trailing-edge edge, the side triangles of section k+1 are
    // rotated by the twist step Δ relative to those of section k, so the TE
    // wedge (≈ 2·atan(1.211·t) ≈ 2.4·t rad) closes by Δ: the upper and lower
    // sides would cross for Δ ≳ 2.4·t. Require Δ ≤ 2·t.
    const double step = std::abs(o.twist_deg) * kPi / 180.0 / (o.n_span - 1);
    if (step > 2.0 * o.thickness) {
      const auto need = static_cast<long long>(
                            std::ceil(std::abs(o.twist_deg) * kPi / 180.0 / (2.0 * o.thickness))) +
                        1;
      fail(where, "twist of " + fmt(o.twist_deg) + " deg over n_span " + std::to_string(o.n_span) +
                      " sections is too coarse for thickness " + fmt(o.thickness) +
                      " (the sides would self-intersect at the trailing edge); use n_span >= " +
                      std::to_string(need));
    }
  }

  const int N = o.n_around / 2;
  const double m = o.max_camber, p = o.camber_position, t = o.thickness;
  // Unit-chord section, counter-clockwise: TE, upper TE→LE, LE, lower LE→TE.
  std::vector<Eigen::Vector2d> upper(N + 1), lower(N + 1);  // index i: station x_i
  for (int i = 0; i <= N; ++i) {
    const double x = i == N ? 1.0 : 0.5 * (1.0 - std::cos(kPi * i / N));
    const double yt = 5.0 * t *
                      (0.2969 * std::sqrt(x) - 0.1260 * x - 0.3516 * x * x + 0.2843 * x * x * x -
                       0.1036 * x * x * x * x);
    double yc = 0.0, slope = 0.0;
    if (m > 0.0) {
      if (x < p) {
        yc = m / (p * p) * (2.0 * p * x - x * x);
        slope = 2.0 * m / (p * p) * (p - x);
      } else {
        yc = m / ((1 - p) * (1 - p)) * ((1.0 - 2.0 * p) + 2.0 * p * x - x * x);
        slope = 2.0 * m / ((1 - p) * (1 - p)) * (p - x);
      }
    }
    const double th = std::atan(slope);
    upper[i] = {x - yt * std::sin(th), yc + yt * std::cos(th)};
    lower[i] = {x + yt * std::sin(th), yc - yt * std::cos(th)};
  }
  upper[0] = lower[0] = {0.0, 0.0};  // round leading edge: one vertex
  upper[N] = lower[N] = {1.0, 0.0};  // closed sharp trailing edge: one vertex
  // Local section index of upper/lower station i.
  auto up_idx = [&](int i) { return i == N ? 0 : N - i; };
  auto lo_idx = [&](int i) { return i == N ? 0 : (i == 0 ? N : N + i); };
  std::vector<Eigen::Vector2d> section(2 * N);
  for (int i = 0; i <= N; ++i) {
    section[up_idx(i)] = upper[i];
    section[lo_idx(i)] = lower[i];
  }

  // Cap triangulation (counter-clockwise seen from +z): quads
  // (U_i, L_i, L_{i+1}, U_{i+1}), split along the diagonal that keeps both
  // triangles positive (the shorter one when both do).
  auto area2 = [&](int a, int b, int c) {
    const Eigen::Vector2d u = section[b] - section[a], w = section[c] - section[a];
    return u.x() * w.y() - u.y() * w.x();
  };
  std::vector<std::array<int, 3>> cap;
  for (int i = 0; i < N; ++i) {
    const std::array<int, 4> q = {up_idx(i), lo_idx(i), lo_idx(i + 1), up_idx(i + 1)};
    std::array<std::array<int, 3>, 2> d02 = {{{q[0], q[1], q[2]}, {q[0], q[2], q[3]}}};
    std::array<std::array<int, 3>, 2> d13 = {{{q[0], q[1], q[3]}, {q[1], q[2], q[3]}}};
    auto valid = [&](const std::array<std::array<int, 3>, 2>& tri) {
      for (const auto& tr : tri) {
        if (tr[0] == tr[1] || tr[1] == tr[2] || tr[0] == tr[2]) continue;
        if (!(area2(tr[0], tr[1], tr[2]) > 0.0)) return false;
      }
      return true;
    };
    const bool ok02 = valid(d02), ok13 = valid(d13);
    if (!ok02 && !ok13) {  // e.g. strong camber at a thick leading edge
      cap.clear();
      break;
    }
    const bool use02 = ok02 && (!ok13 || q[0] == q[1] || q[2] == q[3] ||
                                (section[q[0]] - section[q[2]]).squaredNorm() <=
                                    (section[q[1]] - section[q[3]]).squaredNorm());
    for (const auto& tr : use02 ? d02 : d13) {
      if (tr[0] == tr[1] || tr[1] == tr[2] || tr[0] == tr[2]) continue;
      cap.push_back(tr);
    }
  }
  if (cap.empty()) {
    cap = ear_clip(section);
    if (cap.empty()) {
      fail(where, "the airfoil section polygon self-intersects (max_camber " + fmt(m) +
                      " at camber_position " + fmt(p) + " with thickness " + fmt(t) + ")");
    }
  }

  const int S = o.n_span, A = o.n_around;
  MatX3 V(static_cast<Eigen::Index>(A) * S, 3);
  for (int k = 0; k < S; ++k) {
    const double s = static_cast<double>(k) / (S - 1);
    const double c = o.chord * (1.0 + (o.taper - 1.0) * s);
    const double ang = o.twist_deg * kPi / 180.0 * s;
    const double ca = std::cos(ang), sa = std::sin(ang);
    const double z = k == S - 1 ? o.span : o.span * s;
    for (int j = 0; j < A; ++j) {
      const double x = (section[j].x() - o.twist_axis) * c, y = section[j].y() * c;
      V.row(static_cast<Eigen::Index>(k) * A + j) << ca * x - sa * y, sa * x + ca * y, z;
    }
  }
  const size_t n_faces = 2 * static_cast<size_t>(A) * (S - 1) + 2 * cap.size();
  MatX3i F(static_cast<Eigen::Index>(n_faces), 3);
  Eigen::Index f = 0;
  for (int k = 0; k + 1 < S; ++k)
    for (int j = 0; j < A; ++j) {
      const int a = k * A + j, b = k * A + (j + 1) % A, c = b + A, d = a + A;
      F.row(f++) << a, b, c;
      F.row(f++) << a, c, d;
    }
  const int top = (S - 1) * A;
  for (const auto& tr : cap) {
    F.row(f++) << top + tr[0], top + tr[1], top + tr[2];  // z = span: normal +z
    F.row(f++) << tr[0], tr[2], tr[1];                    // z = 0: normal −z
  }
  return make_mesh(V, F);
}

Mesh cylinder(const CylinderOptions& o) {
  const std::string where = "synth::cylinder";
  require_positive(where, "radius", o.radius);
  require_positive(where, "height", o.height);
  require_int(where, "n_around", o.n_around, 3, 1000000);
  require_int(where, "n_along", o.n_along, 2, 1000000);
  require_vertex_count(where, static_cast<long long>(o.n_around) * o.n_along + 2);
  const int A = o.n_around, L = o.n_along;
  const Eigen::Index nv = static_cast<Eigen::Index>(A) * L + (o.capped ? 2 : 0);
  MatX3 V(nv, 3);
  for (int j = 0; j < L; ++j) {
    const double z = j == L - 1 ? o.height : o.height * j / (L - 1);
    for (int i = 0; i < A; ++i) {
      const double a = 2.0 * kPi * i / A;
      V.row(static_cast<Eigen::Index>(j) * A + i) << o.radius * std::cos(a), o.radius * std::sin(a),
          z;
    }
  }
  const Eigen::Index nf = 2 * static_cast<Eigen::Index>(A) * (L - 1) + (o.capped ? 2 * A : 0);
  MatX3i F(nf, 3);
  Eigen::Index f = 0;
  for (int j = 0; j + 1 < L; ++j)
    for (int i = 0; i < A; ++i) {
      const int a = j * A + i, b = j * A + (i + 1) % A, c = b + A, d = a + A;
      F.row(f++) << a, b, c;
      F.row(f++) << a, c, d;
    }
  if (o.capped) {
    const int c0 = A * L, c1 = A * L + 1, top = (L - 1) * A;
    V.row(c0) << 0.0, 0.0, 0.0;
    V.row(c1) << 0.0, 0.0, o.height;
    for (int i = 0; i < A; ++i) {
      const int i1 = (i + 1) % A;
      F.row(f++) << c0, i1, i;
      F.row(f++) << c1, top + i, top + i1;
    }
  }
  return make_mesh(V, F);
}

Mesh sphere(const SphereOptions& o) {
  const std::string where = "synth::sphere";
  require_positive(where, "radius", o.radius);
  require_int(where, "subdivisions", o.subdivisions, 0, 10);
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> V = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0},
                                    {0, -1, g}, {0, 1, g}, {0, -1, -g}, {0, 1, -g},
                                    {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  std::vector<std::array<int, 3>> T = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& v : V) v.normalize();
  for (int s = 0; s < o.subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      V.push_back((V[static_cast<size_t>(a)] + V[static_cast<size_t>(b)]).normalized());
      const int id = static_cast<int>(V.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<std::array<int, 3>> next;
    next.reserve(4 * T.size());
    for (const auto& t : T) {
      const int ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      next.push_back({t[0], ab, ca});
      next.push_back({t[1], bc, ab});
      next.push_back({t[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    T = std::move(next);
  }
  MatX3 P(static_cast<Eigen::Index>(V.size()), 3);
  for (size_t i = 0; i < V.size(); ++i) {
    P.row(static_cast<Eigen::Index>(i)) = (o.radius * V[i].normalized()).transpose();
  }
  MatX3i F(static_cast<Eigen::Index>(T.size()), 3);
  for (size_t i = 0; i < T.size(); ++i)
    F.row(static_cast<Eigen::Index>(i)) << T[i][0], T[i][1], T[i][2];
  return make_mesh(P, F);
}

Mesh plane(const PlaneOptions& o) {
  const std::string where = "synth::plane";
  require_positive(where, "size_x", o.size_x);
  require_positive(where, "size_y", o.size_y);
  require_int(where, "nx", o.nx, 2, 100000);
  require_int(where, "ny", o.ny, 2, 100000);
  require_vertex_count(where, static_cast<long long>(o.nx) * o.ny);
  const int nx = o.nx, ny = o.ny;
  MatX3 V(static_cast<Eigen::Index>(nx) * ny, 3);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      V.row(static_cast<Eigen::Index>(j) * nx + i)
          << o.size_x * (static_cast<double>(i) / (nx - 1) - 0.5),
          o.size_y * (static_cast<double>(j) / (ny - 1) - 0.5), 0.0;
  MatX3i F(2 * static_cast<Eigen::Index>(nx - 1) * (ny - 1), 3);
  Eigen::Index f = 0;
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      F.row(f++) << a, b, d;
      F.row(f++) << a, d, c;
    }
  return make_mesh(V, F);
}

}  // namespace blend::synth
