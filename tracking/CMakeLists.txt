add_library(artracking STATIC families.c board.c board_file.c tag_pattern.c detect.c detect_rectified.c board_pose.c pose_filter.c board_print.c)
target_include_directories(artracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(artracking PUBLIC arcore PRIVATE apriltag::apriltag apriltag::apriltag-utils PkgConfig::YAML)
