# libcamera frame source (DEEPTAM_WITH_LIBCAMERA: AUTO builds it when pkg-config finds libcamera).
# libcamera's headers need neither exceptions nor RTTI, so the adapter keeps the ports/ flags.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(LIBCAMERA QUIET IMPORTED_TARGET libcamera)
endif()
if(LIBCAMERA_FOUND AND TARGET deeptam_capture_v4l2)
  add_library(deeptam_capture_libcamera STATIC
    ${CMAKE_CURRENT_SOURCE_DIR}/libcamera_source.cc)
  add_library(deeptam::capture_libcamera ALIAS deeptam_capture_libcamera)
  set_target_properties(deeptam_capture_libcamera PROPERTIES EXPORT_NAME capture_libcamera)
  target_include_directories(deeptam_capture_libcamera PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  # The pixel converter lives in the V4L2 library; PkgConfig::LIBCAMERA is public because
  # libcamera_config.h includes libcamera headers.
  target_link_libraries(deeptam_capture_libcamera PUBLIC deeptam_capture_v4l2 PkgConfig::LIBCAMERA)
  deeptam_embedded_flags(deeptam_capture_libcamera)
  message(STATUS "deeptam: libcamera frame source: ON (libcamera ${LIBCAMERA_VERSION})")
elseif(DEEPTAM_WITH_LIBCAMERA STREQUAL "ON")
  message(FATAL_ERROR "deeptam: DEEPTAM_WITH_LIBCAMERA=ON but libcamera (pkg-config libcamera) "
                      "or the V4L2 converter library was not found (apt-get install libcamera-dev)")
else()
  message(STATUS "deeptam: libcamera frame source: OFF (libcamera not found)")
endif()
