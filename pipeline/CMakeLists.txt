# The per-frame pipeline both drivers share: planner, trace, replay, video out (FFmpeg's libraries).
add_library(arpipeline STATIC pipeline.c planner.c trace.c calibration_inputs.c replay.c live.c video_writer.c paper_exposure.c)
target_include_directories(arpipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arpipeline PUBLIC arcore arcapture arlighting artracking arrender arcalib
  PRIVATE PkgConfig::CJSON PkgConfig::LIBAV Threads::Threads)
