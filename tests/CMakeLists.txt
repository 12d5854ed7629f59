add_library(artestutil STATIC test_util.c)
target_compile_definitions(artestutil PUBLIC ARLUX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(artestutil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(artestutil PUBLIC PkgConfig::CMOCKA)

# One executable per test file; each runs in its own process with a timeout.
function(arlux_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE artestutil ${ARGN})
  add_test(NAME ${name} COMMAND ${name})
  # a skip shows as "Skipped" (tu_skip exits 77), never as "Passed"
  set_tests_properties(${name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
endfunction()

arlux_test(test_core_camera arcore)
arlux_test(test_core_pose arcore)
arlux_test(test_core_misc arcore)
arlux_test(test_recording arcapture)
arlux_test(test_synth arsynth arcapture artracking arlighting PkgConfig::CJSON)
add_test(NAME test_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.sh $<TARGET_FILE:arlux>)
# 150 s in release, about 250 s under ASan with the suite running beside it: twice that as the limit
set_tests_properties(test_cli PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
add_test(NAME test_bad_inputs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_bad_inputs.sh $<TARGET_FILE:arlux>)
set_tests_properties(test_bad_inputs PROPERTIES TIMEOUT 300)
add_test(NAME bundled_recording_is_intact COMMAND arlux check ${PROJECT_SOURCE_DIR}/recordings/room-orbit)
arlux_test(test_hdr_files arcapture)
arlux_test(test_lighting_sh arlighting arcore)
arlux_test(test_lighting_lights arlighting arcore)
arlux_test(test_lighting_glossy arlighting arcore)
arlux_test(test_lighting_pipeline arlighting arcore)
arlux_test(test_tracking artracking arcapture arsynth)
arlux_test(test_hdr_fusion arcapture)
# counts the allocations of the live fusion path (its own wrappers of malloc, calloc, realloc)
target_link_options(test_hdr_fusion PRIVATE -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc)
arlux_test(test_bracketing arcapture)

# The fake V4L2 camera, preloaded into test_v4l2 (after the ASan runtime in the sanitizer build).
add_library(fake_v4l2 SHARED fake_v4l2.c)
target_link_libraries(fake_v4l2 PRIVATE ${CMAKE_DL_LIBS} PkgConfig::TURBOJPEG)
arlux_test(test_v4l2 arcapture arsynth)
set(FAKE_PRELOAD $<TARGET_FILE:fake_v4l2>)
if(ARLUX_SANITIZE)
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE ASAN_LIB OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_C_COMPILER} -print-file-name=libubsan.so OUTPUT_VARIABLE UBSAN_LIB OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(FAKE_PRELOAD "${ASAN_LIB}:${UBSAN_LIB}:$<TARGET_FILE:fake_v4l2>")
  # LeakSanitizer at exit with dynamic TLS blocks at a page offset the runtime misreads (the asan test
  # preset's intercept_tls_get_addr=0; README, Tests)
  add_library(lsan_small_tls SHARED lsan_small_tls.c)
  add_executable(test_lsan_dynamic_tls test_lsan_dynamic_tls.c)
  target_link_libraries(test_lsan_dynamic_tls PRIVATE ${CMAKE_DL_LIBS} Threads::Threads)
  add_test(NAME test_lsan_dynamic_tls COMMAND test_lsan_dynamic_tls $<TARGET_FILE:lsan_small_tls>)
  set_tests_properties(test_lsan_dynamic_tls PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77)
endif()
set_tests_properties(test_v4l2 PROPERTIES ENVIRONMENT "LD_PRELOAD=${FAKE_PRELOAD}")

# arlux record, the program itself, through the fake cameras.
add_test(NAME record_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_record_cli.sh $<TARGET_FILE:arlux>)
set_tests_properties(record_cli PROPERTIES ENVIRONMENT "ARLUX_FAKE_PRELOAD=${FAKE_PRELOAD}" TIMEOUT 300)
# arlux run in a virtual X server on the fake cameras: the window against the replay, keys, unplugs.
add_test(NAME run_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_run_cli.sh $<TARGET_FILE:arlux> ${PROJECT_SOURCE_DIR}/recordings/room-orbit)
set_tests_properties(run_cli PROPERTIES ENVIRONMENT "ARLUX_FAKE_PRELOAD=${FAKE_PRELOAD}" TIMEOUT 600 SKIP_RETURN_CODE 77)
add_test(NAME test_readme_cameras COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_readme_cameras.sh $<TARGET_FILE:arlux>
         ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/recordings/room-orbit)
set_tests_properties(test_readme_cameras PROPERTIES ENVIRONMENT "ARLUX_FAKE_PRELOAD=${FAKE_PRELOAD}" TIMEOUT 600 SKIP_RETURN_CODE 77)
arlux_test(test_frame_decode arcapture arcore)
arlux_test(test_calib_files arcalib arcore)
arlux_test(test_calib_response arcalib arsynth arcore)
arlux_test(test_calib_probe arcalib arsynth PkgConfig::CJSON)
arlux_test(test_calib_intrinsics arcalib arcore)
arlux_test(test_material arcalib arcore)
add_test(NAME test_calib_material_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_calib_material_cli.sh $<TARGET_FILE:arlux>)
set_tests_properties(test_calib_material_cli PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)

# The window, under a virtual X server (xvfb-run) when one starts; Mesa's llvmpipe draws it.
add_executable(test_window test_window.c)
target_link_libraries(test_window PRIVATE artestutil arwindow arcapture)
add_test(NAME test_window COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/with_display.sh $<TARGET_FILE:test_window>)
set_tests_properties(test_window PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)

# The renderer: meshes, AO, the GL image against the CPU reference (headless EGL; skipped, and shown
# as skipped, where no GL 4.3 context can be made, unless CI=true).
arlux_test(test_render arrender arcore)
target_link_libraries(test_render PRIVATE PkgConfig::EPOXY)
arlux_test(test_render_cycles arbench arrender arcore)
add_test(NAME test_render_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_render_cli.sh $<TARGET_FILE:arlux>)
set_tests_properties(test_render_cli PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
add_test(NAME test_bench_quick COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_quick.sh $<TARGET_FILE:arlux> ${PROJECT_SOURCE_DIR}/../shared/data)
set_tests_properties(test_bench_quick PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
arlux_test(test_pipeline arpipeline)
arlux_test(test_replay arpipeline arsynth PkgConfig::LIBAV PkgConfig::CJSON)
add_test(NAME test_preview_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_preview_cli.sh $<TARGET_FILE:arlux> ${PROJECT_SOURCE_DIR}/recordings/room-orbit ${PROJECT_SOURCE_DIR}/../shared/data)
set_tests_properties(test_preview_cli PROPERTIES TIMEOUT 300)
add_test(NAME test_import_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_import_cli.sh $<TARGET_FILE:arlux> ${PROJECT_SOURCE_DIR}/recordings/room-orbit)
set_tests_properties(test_import_cli PROPERTIES TIMEOUT 300)
add_test(NAME test_replay_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_replay_cli.sh $<TARGET_FILE:arlux> ${PROJECT_SOURCE_DIR}/recordings/room-orbit)
set_tests_properties(test_replay_cli PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)

# The longest tests first, so that neither core idles at the end of a fresh clone's run (CTest orders
# by COST until it has its own timings in Testing/Temporary/CTestCostData.txt). Seconds under ASan on
# the 2-core machine, as measured (the release build takes about half).
foreach(costed IN ITEMS test_bench_quick:230 test_cli:195 test_tracking:150 test_replay:120 record_cli:90 run_cli:86
                        test_replay_cli:62 test_material:62 test_render_cycles:60 test_readme_cameras:56
                        test_calib_material_cli:52 test_render:49 test_render_cli:40 test_synth:31 test_bad_inputs:29
                        test_calib_probe:29 test_preview_cli:27 test_import_cli:24)
  string(REPLACE ":" ";" pair ${costed})
  list(GET pair 0 name)
  list(GET pair 1 seconds)
  set_tests_properties(${name} PROPERTIES COST ${seconds})
endforeach()
