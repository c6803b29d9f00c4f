#pragma once
// Meshes shared by the ARAP parameterization tests, as the plain arrays the
// solver takes.
#include "libblend/core/mesh.h"
#include "libblend/synth/synth.h"
#include "solvers/deform/arap_param.h"

namespace blend::test {

struct VF {
  solvers::MatX3d V;
  solvers::MatX3int F;
};

inline VF from_mesh(const Mesh& m) { return {solvers::MatX3d(points(m)), faces(m)}; }

/// Three bumps (amplitude 0.08, σ 0.06) on a square patch of a unit sphere.
inline VF bumpy_sphere_patch(int resolution) {
  synth::BumpOptions o;
  o.patch.resolution = resolution;
  o.patch.support = synth::SupportKind::sphere;
  o.patch.support_radius = 1.0;
  o.count = 3;
  o.amplitude = 0.08;
  o.sigma = 0.06;
  return from_mesh(synth::bump_patch(o).mesh);
}

}  // namespace blend::test
