# ports/capture: frame sources. synthetic/ is the renderer (training data, tests, demo).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PNG)
find_package(JPEG)
find_package(Threads REQUIRED)

# io/: files that are never half written (atomic whole-file writes, whole-line appends), for
# everything that writes results: the renderer, `deeptam run`, the .dtq writer.
add_library(deeptam_io STATIC ${CMAKE_CURRENT_SOURCE_DIR}/io/durable_file.cc)
target_include_directories(deeptam_io PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include>)
deeptam_embedded_flags(deeptam_io)

if(PNG_FOUND AND JPEG_FOUND)
  file(GLOB synthetic_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/synthetic/*.cc)
  add_library(deeptam_capture_synthetic STATIC ${synthetic_srcs})
  add_library(deeptam::capture_synthetic ALIAS deeptam_capture_synthetic)
  target_include_directories(deeptam_capture_synthetic PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include>)
  target_link_libraries(deeptam_capture_synthetic PUBLIC Eigen3::Eigen deeptam deeptam_io
                        PRIVATE PNG::PNG JPEG::JPEG Threads::Threads)
  deeptam_embedded_flags(deeptam_capture_synthetic)
  # Same results on every build of one machine: no FMA contraction differences between TUs.
  target_compile_options(deeptam_capture_synthetic PRIVATE -ffp-contract=off)

  # FrameSource playback of TUM RGB-D / 7-Scenes folders, trajectory evaluation, and the
  # FrameSource adapter of the renderer.
  file(GLOB dataset_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dataset/*.cc)
  add_library(deeptam_capture_dataset STATIC ${dataset_srcs}
              ${CMAKE_CURRENT_SOURCE_DIR}/synthetic_frame_source.cc)
  target_link_libraries(deeptam_capture_dataset PUBLIC deeptam_capture_synthetic)
  deeptam_embedded_flags(deeptam_capture_dataset)

  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(deeptam_render_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench/render_bench.cc)
    target_link_libraries(deeptam_render_bench PRIVATE deeptam_capture_synthetic benchmark::benchmark)
    set_target_properties(deeptam_render_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
    deeptam_set_warnings(deeptam_render_bench)
  endif()

else()
  message(STATUS "deeptam: libpng or libjpeg not found; the synthetic renderer is not built")
endif()

# ---- cameras (docs/cameras.md) ----
# DEEPTAM_WITH_V4L2 / DEEPTAM_WITH_LIBCAMERA: AUTO (build when found), ON (fail when missing), OFF.
set(DEEPTAM_WITH_V4L2 AUTO CACHE STRING "V4L2 frame source: AUTO, ON or OFF")
set(DEEPTAM_WITH_LIBCAMERA AUTO CACHE STRING "libcamera frame source: AUTO, ON or OFF")
set_property(CACHE DEEPTAM_WITH_V4L2 PROPERTY STRINGS AUTO ON OFF)
set_property(CACHE DEEPTAM_WITH_LIBCAMERA PROPERTY STRINGS AUTO ON OFF)

if(NOT DEEPTAM_WITH_V4L2 STREQUAL "OFF")
  include(CheckIncludeFileCXX)
  check_include_file_cxx(linux/videodev2.h DEEPTAM_HAVE_VIDEODEV2_H)
  if(DEEPTAM_HAVE_VIDEODEV2_H)
    add_library(deeptam_capture_v4l2 STATIC
      ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_syscalls.cc
      ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/pixel_convert.cc
      ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/v4l2_source.cc)
    add_library(deeptam::capture_v4l2 ALIAS deeptam_capture_v4l2)
    set_target_properties(deeptam_capture_v4l2 PROPERTIES EXPORT_NAME capture_v4l2)
    # Installed headers keep their ports/capture/... paths under include/deeptam/.
    target_include_directories(deeptam_capture_v4l2 PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
    target_link_libraries(deeptam_capture_v4l2 PUBLIC deeptam)
    if(JPEG_FOUND)  # MJPEG decoding
      target_compile_definitions(deeptam_capture_v4l2 PRIVATE DEEPTAM_HAVE_JPEG=1)
      target_link_libraries(deeptam_capture_v4l2 PRIVATE JPEG::JPEG)
    endif()
    deeptam_embedded_flags(deeptam_capture_v4l2)
    # The simulated driver of the tests and fuzzers (not installed).
    add_library(deeptam_capture_v4l2_sim STATIC ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/sim_driver.cc)
    target_link_libraries(deeptam_capture_v4l2_sim PUBLIC deeptam_capture_v4l2)
    deeptam_embedded_flags(deeptam_capture_v4l2_sim)
    message(STATUS "deeptam: V4L2 frame source: ON (MJPEG: ${JPEG_FOUND})")
  elseif(DEEPTAM_WITH_V4L2 STREQUAL "ON")
    message(FATAL_ERROR "deeptam: DEEPTAM_WITH_V4L2=ON but linux/videodev2.h was not found")
  else()
    message(STATUS "deeptam: V4L2 frame source: OFF (linux/videodev2.h not found)")
  endif()
endif()

if(NOT DEEPTAM_WITH_LIBCAMERA STREQUAL "OFF" AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/CMakeLists.txt)
  add_subdirectory(libcamera)
endif()
