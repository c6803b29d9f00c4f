# Numerics on Eigen, mesh-agnostic.
file(GLOB BLEND_SOLVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# Multigrid (issue 8): solvers/multigrid/.
file(GLOB BLEND_MULTIGRID_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/multigrid/*.cpp)
list(APPEND BLEND_SOLVERS_SOURCES ${BLEND_MULTIGRID_SOURCES})
add_library(blend_solvers ${BLEND_SOLVERS_SOURCES})
add_library(libblend::blend_solvers ALIAS blend_solvers)
target_include_directories(blend_solvers PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/libblend>)
target_link_libraries(blend_solvers PUBLIC Eigen3::Eigen PRIVATE CHOLMOD::CHOLMOD Threads::Threads)
# Ceres: solvers/align.cpp (Ceres alignment with a stretch allowance).
find_package(Ceres REQUIRED)
target_link_libraries(blend_solvers PRIVATE Ceres::ceres)
target_compile_options(blend_solvers PRIVATE -Wall -Wextra)
