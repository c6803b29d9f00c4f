# Geometry on OpenMesh: mesh type, operators, pipeline stages, synthetic data.
file(GLOB BLEND_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(blend_core ${BLEND_CORE_SOURCES})
add_library(libblend::blend_core ALIAS blend_core)
target_include_directories(blend_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/libblend>)
target_link_libraries(blend_core PUBLIC blend_solvers OpenMeshCore OpenMeshTools Eigen3::Eigen
                      PRIVATE Threads::Threads CGAL::CGAL)
target_compile_definitions(blend_core PUBLIC _USE_MATH_DEFINES)
target_compile_options(blend_core PRIVATE -Wall -Wextra)
