# Install and export: find_package(deeptam) gives deeptam::deeptam (headers under include/deeptam,
# libdeeptam.a); the components capture_v4l2 and capture_libcamera (when built) give
# deeptam::capture_v4l2 / deeptam::capture_libcamera with their headers under
# include/deeptam/ports/capture/. Everything here is in the install component "devel"
# (`cmake --install BUILD --component devel` installs the package without the CLI).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(DEEPTAM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/deeptam)
install(TARGETS deeptam EXPORT deeptamTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/include/deeptam DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        COMPONENT devel)
install(EXPORT deeptamTargets NAMESPACE deeptam:: DESTINATION ${DEEPTAM_CMAKE_DIR} COMPONENT devel)

# Capture components: one export set each, so a consumer loads (and finds the dependencies of)
# only what it asks for.
set(DEEPTAM_INSTALLED_COMPONENTS "")
set(DEEPTAM_V4L2_NEEDS_JPEG FALSE)
set(_capture_inc ${CMAKE_INSTALL_INCLUDEDIR}/deeptam)
if(TARGET deeptam_capture_v4l2)
  install(TARGETS deeptam_capture_v4l2 EXPORT deeptam_capture_v4l2Targets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel
          INCLUDES DESTINATION ${_capture_inc})
  install(FILES ${PROJECT_SOURCE_DIR}/ports/capture/frame_source.h
          DESTINATION ${_capture_inc}/ports/capture COMPONENT devel)
  install(FILES ${PROJECT_SOURCE_DIR}/ports/capture/v4l2/pixel_convert.h
                ${PROJECT_SOURCE_DIR}/ports/capture/v4l2/v4l2_source.h
                ${PROJECT_SOURCE_DIR}/ports/capture/v4l2/v4l2_syscalls.h
          DESTINATION ${_capture_inc}/ports/capture/v4l2 COMPONENT devel)
  install(EXPORT deeptam_capture_v4l2Targets NAMESPACE deeptam:: DESTINATION ${DEEPTAM_CMAKE_DIR}
          COMPONENT devel)
  list(APPEND DEEPTAM_INSTALLED_COMPONENTS capture_v4l2)
  get_target_property(_v4l2_defs deeptam_capture_v4l2 COMPILE_DEFINITIONS)
  if(_v4l2_defs MATCHES "DEEPTAM_HAVE_JPEG")
    set(DEEPTAM_V4L2_NEEDS_JPEG TRUE)
  endif()
endif()
if(TARGET deeptam_capture_libcamera)
  install(TARGETS deeptam_capture_libcamera EXPORT deeptam_capture_libcameraTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT devel
          INCLUDES DESTINATION ${_capture_inc})
  install(FILES ${PROJECT_SOURCE_DIR}/ports/capture/libcamera/libcamera_source.h
                ${PROJECT_SOURCE_DIR}/ports/capture/libcamera/libcamera_config.h
          DESTINATION ${_capture_inc}/ports/capture/libcamera COMPONENT devel)
  install(EXPORT deeptam_capture_libcameraTargets NAMESPACE deeptam::
          DESTINATION ${DEEPTAM_CMAKE_DIR} COMPONENT devel)
  list(APPEND DEEPTAM_INSTALLED_COMPONENTS capture_libcamera)
endif()

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/deeptamConfig.cmake.in
  ${PROJECT_BINARY_DIR}/deeptamConfig.cmake INSTALL_DESTINATION ${DEEPTAM_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/deeptamConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/deeptamConfig.cmake ${PROJECT_BINARY_DIR}/deeptamConfigVersion.cmake
        DESTINATION ${DEEPTAM_CMAKE_DIR} COMPONENT devel)
