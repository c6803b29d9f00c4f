find_package(CLI11 REQUIRED)
# The blend command-line program: one source per subcommand group.
file(GLOB BLEND_EXPERIMENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(blend ${BLEND_EXPERIMENT_SOURCES})
target_link_libraries(blend PRIVATE libblend CLI11::CLI11)
target_compile_options(blend PRIVATE -Wall -Wextra)
install(TARGETS blend RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
