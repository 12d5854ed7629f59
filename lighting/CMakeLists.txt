add_library(arlighting STATIC sh_basis.c sh_project.c sh_rotate.c probe_map.c lights.c cubemap.c glossy.c lighting_pipeline.c env_formats.c)
target_include_directories(arlighting PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arlighting PUBLIC arcore)
