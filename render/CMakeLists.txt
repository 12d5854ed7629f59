# The renderer: meshes (assimp), ambient occlusion (Embree 3), GL 4.3 shading on the caller's
# context (libepoxy), a headless EGL context, and the CPU reference of the same model.
find_package(assimp REQUIRED)
find_package(embree 3 REQUIRED)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)

# The GLSL sources become C strings at build time (their file names stay in error messages).
set(SHADERS mesh.vert mesh.frag shadow.vert shadow.frag shadow_linear.frag ao_gather.comp)
set(SHADER_C ${CMAKE_CURRENT_BINARY_DIR}/shaders_embedded.c)
string(REPLACE ";" "," SHADER_LIST "${SHADERS}")
list(TRANSFORM SHADERS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/shaders/ OUTPUT_VARIABLE SHADER_FILES)
add_custom_command(OUTPUT ${SHADER_C}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SHADER_C} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/shaders -DFILES=${SHADER_LIST}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake ${SHADER_FILES}
  COMMENT "embedding the shaders")

add_library(arrender STATIC mesh.c material.c ao_bake.c mesh_file_check.c ao_gpu.c render_lighting.c render_output.c
  scene_file.c scene.c compositor.c gl_program.c renderer_gl.c context_egl.c reference_cpu.c ${SHADER_C})
target_include_directories(arrender PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${EMBREE_INCLUDE_DIRS})
target_link_libraries(arrender PUBLIC arcore arlighting
  PRIVATE PkgConfig::YAML assimp::assimp ${EMBREE_LIBRARIES} PkgConfig::EPOXY PkgConfig::EGL OpenMP::OpenMP_C)
