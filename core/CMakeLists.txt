add_library(arcore STATIC
  error.c log.c input_file.c clock.c timing.c rng.c hash.c image.c frame_meta.c
  camera.c camera_pinhole.c camera_fisheye.c pose.c pose_file.c json_numbers.c
  cv_bridge.cpp)
target_include_directories(arcore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arcore PUBLIC m PRIVATE PkgConfig::CGLM PkgConfig::YAML PkgConfig::CJSON ${OpenCV_LIBS})
target_include_directories(arcore SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS}) # its headers warn under clang
