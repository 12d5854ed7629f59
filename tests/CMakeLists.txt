add_library(artestutil STATIC test_util.c)
target_compile_definitions(artestutil PUBLIC ARLUX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(artestutil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(artestutil PUBLIC PkgConfig::CMOCKA)

# One executable per test file; each runs in its own process with a timeout.
function(arlux_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE artestutil ${ARGN})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 300)
endfunction()

arlux_test(test_core_camera arcore)
arlux_test(test_core_pose arcore)
arlux_test(test_core_misc arcore)
arlux_test(test_recording arcapture)
arlux_test(test_synth arsynth arcapture artracking PkgConfig::CJSON)
