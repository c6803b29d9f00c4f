# Plug-ins that live outside the library and register themselves by name,
# as a user's own static library would: the blend program and the tests link
# them and call their register_…() functions.
add_library(blend_examples STATIC laplacian_coords_method.cpp counting_solver.cpp)
target_include_directories(blend_examples PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(blend_examples PUBLIC libblend)
target_compile_options(blend_examples PRIVATE -Wall -Wextra)
