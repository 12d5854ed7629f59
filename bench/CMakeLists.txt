add_library(arbench STATIC bench_common.c bench_lighting.c bench_tracking.c bench_hdr.c bench_calib.c bench_render.c bench_cycles.c bench_replay.c bench_material.c)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
target_include_directories(arbench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arbench PUBLIC arcore PRIVATE arcapture arlighting artracking arcalib arsynth arrender arpipeline PkgConfig::CJSON PkgConfig::NLOPT)
