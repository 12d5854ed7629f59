add_library(artracking STATIC board.c tag_pattern.c)
target_include_directories(artracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(artracking PUBLIC arcore PRIVATE apriltag::apriltag apriltag::apriltag-utils)
