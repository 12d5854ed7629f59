add_library(arcalib STATIC material_model.c material_fit.c material_table.c material_file.c material_experiment.c calib_files.c intrinsics.c response.c response_robertson.c probe_pose.c probe_session.c session_frames.c response_session.c)
target_include_directories(arcalib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arcalib PUBLIC arcore arcapture artracking arrender arlighting PRIVATE PkgConfig::YAML)
