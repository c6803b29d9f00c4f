#include "libblend/analysis/sweep.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "libblend/core/errors.h"
#include "libblend/core/geometry.h"
#include "libblend/core/topology.h"
#include "libblend/pipeline/gates.h"
#include "libblend/pipeline/region.h"

namespace blend {

namespace {

// Uniform in [0, 1) from the generator's raw output (the same numbers on
// every standard library, unlike std::uniform_real_distribution).
double uniform(std::mt19937& gen) { return static_cast<double>(gen()) / 4294967296.0; }

}  // namespace

int interior_vertex(const Mesh& mesh) {
  std::vector<int> rim;
  for (const auto& loop : boundary_loops(mesh)) rim.insert(rim.end(), loop.begin(), loop.end());
  if (rim.empty()) return 0;
  const auto d = edge_geodesic_distance(mesh, rim);
  int best = 0;
  for (int v = 0; v < static_cast<int>(d.size()); ++v)
    if (std::isfinite(d[v]) && (!std::isfinite(d[best]) || d[v] > d[best])) best = v;
  return best;
}

Mesh cut_disk(const Mesh& source, int center, double radius) {
  RegionOptions ro;
  ro.method = RegionMethod::Geodesic;
  ro.radius = radius;
  return extract_region(source, {center}, ro).mesh;
}

int relief_center(const Mesh& source, double radius, int candidates, unsigned seed) {
  struct Candidate {
    int vertex;
    size_t size;
    double away;
  };
  std::vector<Candidate> found;
  for (int v : sample_vertices(source, candidates, seed)) {
    try {
      const Mesh disk = cut_disk(source, v, radius);
      found.push_back({v, disk.n_vertices(), facing_away_share(disk)});
    } catch (const TopologyError&) {
    }
  }
  // The largest height field (a ball cut short by a boundary or lying on a
  // small piece of the source, an eye or a tooth, is smaller); without
  // one, the ball closest to being one.
  constexpr double kHeightField = 0.01;
  int best = -1;
  const Candidate* pick = nullptr;
  for (const auto& c : found) {
    const bool field = c.away <= kHeightField;
    if (!pick) {
      pick = &c;
      continue;
    }
    const bool pick_field = pick->away <= kHeightField;
    if (field && (!pick_field || c.size > pick->size)) pick = &c;
    if (!field && !pick_field && c.away < pick->away) pick = &c;
  }
  if (pick) best = pick->vertex;
  if (best < 0)
    throw TopologyError("relief centre: no candidate's ball of radius " + std::to_string(radius) +
                        " is a disk");
  return best;
}

Mesh place_patch(const Mesh& patch, const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                 double size, double lift, double spin) {
  if (!(size > 0) || !std::isfinite(size)) throw InvalidInput("place patch: size must be positive");
  if (!(normal.norm() > 0) || !normal.allFinite())
    throw InvalidInput("place patch: the normal must be a non-zero vector");
  const auto X = points(patch);
  const MatX3 N = face_normals(patch);
  const Eigen::VectorXd A = face_areas(patch);
  Eigen::Vector3d up = (N.transpose() * A);
  if (!(up.norm() > 0)) throw InvalidInput("place patch: the patch has no mean normal");
  up.normalize();
  const Eigen::Vector3d c = X.colwise().mean().transpose();
  const double scale = size / bounding_box_diagonal(patch);
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(spin, n) *
                             Eigen::Quaterniond::FromTwoVectors(up, n))
                                .toRotationMatrix();
  const Eigen::Vector3d at = point + lift * size * n;
  MatX3 V(X.rows(), 3);
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    V.row(i) = (at + scale * (R * (X.row(i).transpose() - c))).transpose();
  return with_points(patch, V);
}

std::vector<int> sample_vertices(const Mesh& base, int count, unsigned seed) {
  if (count < 0) throw InvalidInput("sample vertices: count must be >= 0");
  const Eigen::VectorXd A = face_areas(base);
  std::vector<double> cumulative(base.n_vertices(), 0.0);
  for (auto f : base.faces())
    for (auto v : base.fv_range(f)) cumulative[v.idx()] += A[f.idx()] / 3.0;
  for (size_t i = 1; i < cumulative.size(); ++i) cumulative[i] += cumulative[i - 1];
  if (cumulative.empty() || !(cumulative.back() > 0))
    throw InvalidInput("sample vertices: the mesh has no area");
  std::mt19937 gen(seed);
  std::vector<int> out;
  for (int k = 0; k < count; ++k) {
    const double u = uniform(gen) * cumulative.back();
    out.push_back(static_cast<int>(std::upper_bound(cumulative.begin(), cumulative.end(), u) -
                                   cumulative.begin()));
    out.back() = std::min(out.back(), static_cast<int>(cumulative.size()) - 1);
  }
  return out;
}

int SweepResult::succeeded() const {
  return static_cast<int>(std::count_if(cases.begin(), cases.end(),
                                        [](const SweepCase& c) { return c.ok; }));
}

int SweepResult::clean() const {
  return static_cast<int>(std::count_if(cases.begin(), cases.end(),
                                        [](const SweepCase& c) { return c.clean(); }));
}

double SweepResult::success_rate() const {
  return cases.empty() ? 0.0 : static_cast<double>(succeeded()) / static_cast<double>(cases.size());
}

SweepResult run_sweep(const std::vector<NamedMesh>& bases, const std::vector<NamedMesh>& patches,
                      const SweepOptions& options, const SweepObserver& observe) {
  if (options.positions < 0) throw InvalidInput("sweep: positions must be >= 0");
  if (!(options.patch_size > 0) || !std::isfinite(options.patch_size))
    throw InvalidInput("sweep: patch size must be positive");
  validate(options.transfer);
  SweepResult result;
  for (size_t b = 0; b < bases.size(); ++b) {
    const Mesh& base = bases[b].mesh;
    const MatX3 normals = vertex_normals(base);
    const double size = options.patch_size * bounding_box_diagonal(base);
    const auto where = sample_vertices(base, options.positions, options.seed + 7919u * b);
    std::mt19937 spin_gen(options.seed * 31u + static_cast<unsigned>(b));
    for (int k = 0; k < options.positions; ++k) {
      const int v = where[static_cast<size_t>(k)];
      const double spin = 2.0 * M_PI * uniform(spin_gen);
      for (const auto& p : patches) {
        SweepCase c;
        c.base = bases[b].name;
        c.patch = p.name;
        c.position = k;
        c.base_vertex = v;
        const Mesh placed = place_patch(p.mesh, points(base).row(v).transpose(),
                                        normals.row(v).transpose(), size, options.lift, spin);
        TransferResult r;
        try {
          r = transfer(placed, base, {}, options.transfer);
          c.ok = true;
          c.warnings = r.warnings;
          for (const auto& g : r.gates)
            if (!g.passed) c.failed_gates.push_back(g.name);
          c.seconds = r.seconds;
        } catch (const InvalidInput& e) {
          c.error_type = "InvalidInput";
          c.message = e.what();
        } catch (const TopologyError& e) {
          c.error_type = dynamic_cast<const CannotFit*>(&e) ? "CannotFit" : "TopologyError";
          c.message = e.what();
        } catch (const SolverError& e) {
          c.error_type = "SolverError";
          c.message = e.what();
        }
        if (observe) observe(c, placed, c.ok ? &r : nullptr);
        result.cases.push_back(std::move(c));
      }
    }
  }
  return result;
}

}  // namespace blend
