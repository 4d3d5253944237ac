# ports/capture: the cameras (FrameSource, V4L2, libcamera): board code, embedded rules.
find_package(JPEG)  # MJPEG decoding of V4L2 frames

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
