# The window and the drawings over its frames: a library of its own, so that tests use it too.
add_library(arwindow STATIC overlay.c window_glfw.c)
target_include_directories(arwindow PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arwindow PUBLIC arcore PRIVATE PkgConfig::GLFW PkgConfig::EPOXY)

add_executable(arlux main.c cli.c cmd_info.c cmd_check.c cmd_synth.c cmd_sh.c cmd_track.c cmd_board.c cmd_fuse.c cmd_hdr.c cmd_record.c cmd_devices.c cmd_calib.c cmd_calib_intrinsics.c cmd_calib_probe.c cmd_calib_material.c cmd_render.c cmd_replay.c cmd_import.c cmd_run.c run_overlays.c cmd_bench.c cmd_bench_report.c preview.c)
target_link_libraries(arlux PRIVATE Threads::Threads arcore arcapture arlighting artracking arcalib arsynth arrender arpipeline arbench arwindow PkgConfig::CJSON)
target_compile_definitions(arlux PRIVATE ARLUX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# A command's --help page is one string, some longer than the 4,095 bytes C99 promises every
# compiler takes; GCC and Clang take any length.
target_compile_options(arlux PRIVATE -Wno-overlength-strings)
