add_library(arsynth STATIC environment.c box.c sensor.c render.c trajectory.c truth.c synth_session.c)
target_include_directories(arsynth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arsynth PUBLIC arcore PRIVATE arcapture arlighting artracking PkgConfig::CJSON OpenMP::OpenMP_C)
