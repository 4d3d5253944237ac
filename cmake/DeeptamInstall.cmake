# Install and export: find_package(deeptam) gives deeptam::deeptam.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

install(TARGETS deeptam EXPORT deeptamTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/include/deeptam DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT deeptamTargets NAMESPACE deeptam:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/deeptam)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/deeptamConfig.cmake.in
  ${PROJECT_BINARY_DIR}/deeptamConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/deeptam)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/deeptamConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/deeptamConfig.cmake ${PROJECT_BINARY_DIR}/deeptamConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/deeptam)
