# Numerics on Eigen, mesh-agnostic: linear/ (SPD backends), multigrid/,
# deform/ (ARAP, biharmonic, parameterization), common/ (kernels, parallel loop).
blend_add_library(blend_solvers solvers
  PUBLIC Eigen3::Eigen PRIVATE CHOLMOD::CHOLMOD Threads::Threads)
blend_precompile(blend_solvers ${BLEND_PCH_EIGEN})
