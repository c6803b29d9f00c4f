#pragma once
// Biharmonic deformation: the paper's comparison method (§3.3, figure 14c;
// DESIGN.md §1 stage 8). Given rest positions V0 and prescribed
// displacements d_k on a constrained vertex set, find the displacement field
// d with
//
//     Δ² d = 0 on the free vertices,   d = d_k on the constrained ones,
//
// discretised as the minimiser of ½ dᵀ Q d with Q = L M⁻¹ L (L the cotangent
// Laplacian of V0, negative semi-definite; M the lumped mass matrix), i.e.
// Q_ff d_f = −Q_fk d_k. Deformed positions are V0 + d. x, y, z are solved in
// one 3-column call. Biharmonic fields contain every affine field, so rigid
// translations and (on flat meshes) linear displacement fields are
// reproduced exactly; rotations are not preserved locally, which is why
// features tilt (figure 14c) and ARAP is the default.
//
// Conditioning: Q squares the Laplacian's condition number (on meshes of
// hundreds of thousands of vertices one direct solve leaves relative
// residuals far above the tolerance, DESIGN.md §1).
// The residual is therefore always measured in split form,
// r_f = (L M⁻¹ (L d))_f — two Laplacian applications, never the assembled
// Q — and, while it exceeds `refinement_threshold`, corrected by iterative
// refinement with the factor of Q_ff (up to `max_refinement_steps`). The
// achieved residual is reported, never assumed.
//
// Conventions: V0 is #V by 3 rest positions, F is #F by 3 triangle vertex
// indices, `constrained` lists vertex indices (unique, any order; row k of a
// displacement/target block belongs to constrained[k]).
//
// Errors: SolverError, message prefixed "biharmonic: ", for V0 not finite or
// empty, F out of range or repeating a vertex in a face, constrained indices
// out of range or repeated, an empty constrained set, a connected component
// (or a vertex in no triangle) without a constrained vertex, a singular
// constrained system, displacements/targets not #constrained by 3 or not
// finite, solve before a successful precompute(), invalid options.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "solvers/common/cotan.h"
#include "solvers/linear/linear_solver.h"

namespace blend::solvers {

struct BiharmonicOptions {
  MassKind mass = MassKind::Voronoi;  ///< lumped mass M in Q = L M⁻¹ L
  std::string backend = "cholmod";    ///< make_linear_solver name for Q_ff
  LinearSolverOptions linear_solver{};
  CotanOptions cotan{};
  /// Refine while the split-form relative residual exceeds this (finite, ≥ 0).
  double refinement_threshold = 1e-10;
  /// At most this many refinement steps per solve (≥ 0; 0 disables).
  int max_refinement_steps = 3;
};

struct BiharmonicResult {
  RowMatX3 positions;      ///< #V by 3: V0 + displacements
  RowMatX3 displacements;  ///< #V by 3: d (constrained rows exactly as given)
  /// Split-form relative residual ‖(L M⁻¹ L d)_f‖ / ‖(L M⁻¹ L d_k)_f‖ (the
  /// absolute value when the right-hand side is 0), max over x, y, z.
  double relative_residual = 0.0;
  int refinement_steps = 0;          ///< refinement steps taken
  double precompute_seconds = 0.0;   ///< of the precompute() used
  double solve_seconds = 0.0;        ///< this solve, refinement included
};

/// Stateful biharmonic deformer: factors Q_ff once per mesh and constrained
/// set; any number of displacement sets reuse it.
///
///   BiharmonicDeformer bh;
///   bh.precompute(V0, F, handles);
///   BiharmonicResult r = bh.solve_targets(targets);  // or solve(displacements)
///
/// Not thread-safe; movable, not copyable.
class BiharmonicDeformer {
 public:
  BiharmonicDeformer();
  ~BiharmonicDeformer();
  BiharmonicDeformer(BiharmonicDeformer&&) noexcept;
  BiharmonicDeformer& operator=(BiharmonicDeformer&&) noexcept;
  BiharmonicDeformer(const BiharmonicDeformer&) = delete;
  BiharmonicDeformer& operator=(const BiharmonicDeformer&) = delete;

  /// Builds L, M and Q = L M⁻¹ L of V0 (#V by 3) / F (#F by 3) and factors
  /// Q_ff with `constrained` eliminated. Throws SolverError on invalid
  /// input; on a throw the object is not ready().
  void precompute(const Eigen::Ref<const RowMatX3>& V0, const Eigen::Ref<const RowMatX3i>& F,
                  const std::vector<int>& constrained, const BiharmonicOptions& options = {});

  /// Displacements of the constrained vertices (#constrained by 3, row k for
  /// constrained()[k]) → the biharmonic displacement field and V0 + d.
  BiharmonicResult solve(const Eigen::Ref<const RowMatX3>& displacements);
  /// Same with target positions: d_k = targets.row(k) − V0.row(constrained[k]).
  BiharmonicResult solve_targets(const Eigen::Ref<const RowMatX3>& targets);

  bool ready() const;
  const std::vector<int>& constrained() const;
  Eigen::Index num_vertices() const;
  /// Seconds of the last precompute() (operators + factorization).
  double precompute_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-shot: precompute + solve_targets. `targets` is #constrained by 3.
BiharmonicResult biharmonic_deform(const Eigen::Ref<const RowMatX3>& V0,
                                   const Eigen::Ref<const RowMatX3i>& F,
                                   const std::vector<int>& constrained,
                                   const Eigen::Ref<const RowMatX3>& targets,
                                   const BiharmonicOptions& options = {});

}  // namespace blend::solvers
