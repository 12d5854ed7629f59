add_library(arcalib STATIC calib_files.c intrinsics.c response.c response_robertson.c probe_pose.c probe_session.c session_frames.c response_session.c)
target_include_directories(arcalib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arcalib PUBLIC arcore arcapture artracking PRIVATE PkgConfig::YAML)
