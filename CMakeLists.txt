cmake_minimum_required(VERSION 3.21)
project(deeptam VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(DEEPTAM_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(DEEPTAM_TOP_LEVEL ON)
endif()

option(DEEPTAM_BUILD_TESTS "Build the tests" ${DEEPTAM_TOP_LEVEL})
option(DEEPTAM_BUILD_TOOLS "Build the deeptam command" ${DEEPTAM_TOP_LEVEL})
option(DEEPTAM_BUILD_EXAMPLES "Build the examples" ${DEEPTAM_TOP_LEVEL})
option(DEEPTAM_BUILD_FUZZERS "Build libFuzzer targets (clang only)" OFF)
option(DEEPTAM_WERROR "Treat warnings as errors" OFF)
set(DEEPTAM_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")

include(DeeptamWarnings)
include(DeeptamIsa)

if(DEEPTAM_SANITIZE)
  add_compile_options(-fsanitize=${DEEPTAM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${DEEPTAM_SANITIZE})
  if(DEEPTAM_SANITIZE MATCHES "undefined")
    # The library is built without RTTI (embedded flags), so UBSan's vptr check cannot work on
    # its classes, and an RTTI user of them (the OpenCV peer) would fail to link (typeinfo).
    add_compile_options(-fno-sanitize=vptr)
  endif()
endif()

# Same float results on every target (issue #11 determinism, docs/reliability.md): no FMA
# contraction (aarch64 GCC fuses a*b+c by default, x86-64 baseline cannot). Eigen's own SIMD
# is off for the same reason (lib/CMakeLists.txt).
add_compile_options(-ffp-contract=off)

if(DEEPTAM_BUILD_TESTS)
  enable_testing()  # before any add_subdirectory: cli/ and ports/ register tests too
endif()

include(${CMAKE_CURRENT_SOURCE_DIR}/ports/opencv/find_opencv.cmake)  # optional OpenCV (docs/opencv.md)
add_subdirectory(lib)
add_subdirectory(ports)
add_subdirectory(host)
add_subdirectory(quant)
if(DEEPTAM_BUILD_TOOLS)
  add_subdirectory(cli)
  add_subdirectory(python)
  add_subdirectory(bench)
endif()
if(DEEPTAM_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(DEEPTAM_BUILD_TESTS)
  add_subdirectory(tests)
endif()

include(DeeptamInstall)
if(DEEPTAM_TOP_LEVEL)
  include(DeeptamPackage)
endif()
