#pragma once
// Placement sweeps: how often a transfer succeeds on real meshes. A disk is
// cut out of a detail source (a geodesic ball, cut_disk), scaled to a
// fraction of each base's bounding-box diagonal, and placed a little above
// the base at positions drawn at random (area-weighted, fixed seed), facing
// along the base's normal with a random spin; then transfer() runs with the
// given options. Every case records its outcome: success, or the stage and
// type of the error, and its per-stage times. docs/sweep.md.
#include <functional>
#include <string>
#include <vector>

#include "libblend/core/mesh.h"
#include "libblend/pipeline/transfer.h"

namespace blend {

/// The vertex of an open mesh farthest (edge path) from its boundary; vertex
/// 0 for a closed mesh.
int interior_vertex(const Mesh& mesh);

/// The topological disk of `source` within geodesic `radius` (edge-path
/// length) of `center`: extract_region with one seed, so enclosed holes are
/// filled and a ball that wraps around is refused (TopologyError).
Mesh cut_disk(const Mesh& source, int center, double radius);

/// A centre for cut_disk whose disk is a piece of relief rather than a limb:
/// among `candidates` vertices drawn by area (sample_vertices, `seed`), the
/// one whose disk of `radius` is the largest height field (at most 1% of its
/// area facing away from its mean normal, facing_away_share in
/// libblend/pipeline/gates.h); without one, the disk closest to being one.
/// Candidates whose ball is no disk are skipped; throws
/// TopologyError when none is one.
int relief_center(const Mesh& source, double radius, int candidates = 32, unsigned seed = 1);

/// `patch` scaled so that its bounding-box diagonal is `size`, rotated so
/// that its area-weighted mean normal is `normal` and spun by `spin`
/// radians about it, with its centroid at point + lift × size × normal.
Mesh place_patch(const Mesh& patch, const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                 double size, double lift, double spin);

/// `count` base vertices drawn with probability proportional to their area
/// (a third of their faces'), reproducibly from `seed`.
std::vector<int> sample_vertices(const Mesh& base, int count, unsigned seed);

struct NamedMesh {
  std::string name;
  Mesh mesh;
};

struct SweepOptions {
  int positions = 10;        ///< positions per base and patch
  double patch_size = 0.2;   ///< patch diagonal / base diagonal
  double lift = 0.02;        ///< gap above the base, fraction of the patch diagonal
  unsigned seed = 1;
  TransferOptions transfer{};
};

struct SweepCase;
/// Called after every case with the placed patch and, when it succeeded,
/// the transfer's result (nullptr otherwise): to write or inspect them.
using SweepObserver =
    std::function<void(const SweepCase&, const Mesh& placed, const TransferResult* result)>;

struct SweepCase {
  std::string base, patch;
  int position = 0;          ///< index of the position on this base
  int base_vertex = -1;      ///< the base vertex the patch was placed over
  bool ok = false;
  std::string error_type;    ///< CannotFit, InvalidInput, TopologyError, SolverError (empty when ok)
  std::string message;       ///< the error's message (its stage first)
  std::vector<std::string> warnings;
  std::vector<std::string> failed_gates;  ///< names of the quality gates that failed
  bool clean() const { return ok && failed_gates.empty(); }  ///< what --strict accepts
  TransferTimings seconds;
};

struct SweepResult {
  std::vector<SweepCase> cases;
  int succeeded() const;
  double success_rate() const;  ///< succeeded / cases (0 for none)
  int clean() const;            ///< succeeded with every quality gate passed
};

/// Every patch at `positions` positions over every base. Patches are
/// placed by place_patch; bases must be valid manifold meshes.
SweepResult run_sweep(const std::vector<NamedMesh>& bases, const std::vector<NamedMesh>& patches,
                      const SweepOptions& options = {}, const SweepObserver& observe = {});

}  // namespace blend
