# Mesh files, JSON, atomic writes.
file(GLOB BLEND_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(blend_io ${BLEND_IO_SOURCES})
add_library(libblend::blend_io ALIAS blend_io)
target_include_directories(blend_io PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/libblend>)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(blend_io PUBLIC blend_core nlohmann_json::nlohmann_json PRIVATE OpenSSL::Crypto OpenEXR::OpenEXR PNG::PNG)
target_compile_options(blend_io PRIVATE -Wall -Wextra)
