# The headless software rasterizer (PNG through libpng).
blend_add_library(blend_render render PUBLIC blend_core PRIVATE blend_io PNG::PNG
  nlohmann_json::nlohmann_json)
