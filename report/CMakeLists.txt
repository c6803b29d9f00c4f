# The interactive HTML report: self-contained pages with three.js (Debian's
# libjs-three, read when a page is written and embedded in it).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
set(BLEND_THREE_DIR /usr/share/javascript/three CACHE PATH
    "Folder of three.js (three.min.js, examples/js/controls/OrbitControls.js)")
blend_add_library(blend_report report
  PUBLIC blend_analysis blend_render blend_io nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto)
target_compile_definitions(blend_report PRIVATE BLEND_THREE_DIR="${BLEND_THREE_DIR}")
