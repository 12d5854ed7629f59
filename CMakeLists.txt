cmake_minimum_required(VERSION 3.25)
project(arlux VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(ARLUX_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Werror)
add_compile_definitions(_POSIX_C_SOURCE=200809L _DEFAULT_SOURCE ARLUX_VERSION="${PROJECT_VERSION}")
if(ARLUX_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(CGLM REQUIRED IMPORTED_TARGET cglm)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(SPNG REQUIRED IMPORTED_TARGET spng)
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
find_package(ZLIB REQUIRED)
find_package(OpenEXR 3.1 REQUIRED)
# OpenCV: Debian's CMake config ships only with the libopencv-dev meta package, which pulls in
# far more (contrib, dnn, viz); find the three -dev components we install by hand instead.
find_path(OpenCV_INCLUDE_DIRS opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
set(OpenCV_LIBS)
foreach(part core imgproc calib3d imgcodecs)
  find_library(OpenCV_${part}_LIBRARY opencv_${part} REQUIRED)
  list(APPEND OpenCV_LIBS ${OpenCV_${part}_LIBRARY})
endforeach()
find_package(apriltag REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS C)

# Dependencies point one way: core <- capture, lighting, tracking <- synth <- app.
add_subdirectory(core)
add_subdirectory(capture)
add_subdirectory(lighting)
add_subdirectory(tracking)
add_subdirectory(synth)
add_subdirectory(app)

enable_testing()
add_subdirectory(tests)
