# The headless software rasterizer (PNG through libpng).
blend_add_library(blend_render render PUBLIC blend_core PRIVATE blend_io PNG::PNG
  nlohmann_json::nlohmann_json)
# Text: DejaVu Sans (fonts-dejavu-core) through stb_truetype (libstb-dev).
set(BLEND_FONT_DIR /usr/share/fonts/truetype/dejavu CACHE PATH "Folder of DejaVuSans.ttf")
find_path(BLEND_STB_INCLUDE stb/stb_truetype.h REQUIRED)
target_include_directories(blend_render SYSTEM PRIVATE ${BLEND_STB_INCLUDE})
target_compile_definitions(blend_render PRIVATE BLEND_FONT_DIR="${BLEND_FONT_DIR}")
