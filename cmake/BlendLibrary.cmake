# blend_add_library(NAME DIR [PUBLIC deps...] [PRIVATE deps...])
# One static library per room: every .cpp under DIR (recursively), the
# repository root as the include root, warnings on.
function(blend_add_library name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${dir}/*.cpp)
  add_library(${name} ${srcs})
  add_library(libblend::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/libblend>)
  target_link_libraries(${name} ${ARGN})
  target_compile_options(${name} PRIVATE -Wall -Wextra)
endfunction()
