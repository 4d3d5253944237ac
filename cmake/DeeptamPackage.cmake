# Debian packages with CPack (docs/boards.md): one `deeptam` .deb per target architecture
# (amd64 from a host build, arm64 / armhf from the aarch64 / armhf presets) holding the command,
# the library, its headers and CMake config (cmake/DeeptamInstall.cmake), and the shipped int8
# models with their cards under share/deeptam/models (where the installed command finds them,
# cli/model_dir.h). Build it with `cmake --build BUILD --target package`; the .deb lands in
# BUILD/packages. Depends comes from dpkg-shlibdeps on the installed binaries, so it names
# exactly the shared libraries the command links (scripts/deb-test.sh checks it by running the
# arm64 package in a root holding only those dependencies).
if(NOT DEEPTAM_BUILD_TOOLS)
  return()  # the package is the command's: without it there is nothing to run the models with
endif()

foreach(model deeptam-edge deeptam-full)
  if(IS_DIRECTORY ${PROJECT_SOURCE_DIR}/models/${model}/int8)
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/${model}/int8
            DESTINATION ${CMAKE_INSTALL_DATADIR}/deeptam/models/${model} COMPONENT models)
    install(FILES ${PROJECT_SOURCE_DIR}/models/${model}/README.md
            DESTINATION ${CMAKE_INSTALL_DATADIR}/deeptam/models/${model} COMPONENT models)
  endif()
endforeach()
# A short sequence for a first `deeptam run` on the board (and the package test):
# 12 rendered frames, 320x240, TUM RGB-D layout (share/deeptam/samples/scene_0000), rendered at
# install time, so no image files are committed. By the command just built; in a cross build by
# DEEPTAM_SAMPLE_RENDERER, a host build's deeptam, when given (the renderer is float-heavy and
# takes minutes under qemu instead of a second), else by the target's under the emulator.
set(DEEPTAM_SAMPLE_RENDERER "" CACHE FILEPATH
    "A host deeptam that renders the packaged sample sequence in a cross build (default: the target's under the emulator)")
if(TARGET deeptam_synthetic)
  if(CMAKE_CROSSCOMPILING AND DEEPTAM_SAMPLE_RENDERER)
    set(_render ${DEEPTAM_SAMPLE_RENDERER})
  else()
    set(_render ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:deeptam_cli>)
  endif()
  list(APPEND _render render --scenes 1 --frames 12 --size 320x240 --fps 1 --seed 23 --threads 2)
  list(JOIN _render "\" \"" _render)
  install(CODE "
    set(_out \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/deeptam/samples\")
    message(STATUS \"Rendering: \${_out}/scene_0000 (12 frames)\")
    file(REMOVE_RECURSE \"\${_out}\")
    execute_process(COMMAND \"${_render}\" --out \"\${_out}\" RESULT_VARIABLE _rc OUTPUT_QUIET)
    if(NOT _rc EQUAL 0)
      message(FATAL_ERROR \"deeptam render failed (\${_rc})\")
    endif()" COMPONENT models)
endif()
install(FILES ${PROJECT_SOURCE_DIR}/models/README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/deeptam/models
        COMPONENT models)
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT models)

if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(DEEPTAM_DEB_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
  set(DEEPTAM_DEB_ARCH armhf)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
  set(DEEPTAM_DEB_ARCH amd64)
else()
  message(STATUS "deeptam: no Debian architecture for ${CMAKE_SYSTEM_PROCESSOR}; no .deb")
  return()
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME deeptam)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "deeptam-edge developers <deeptam-edge@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "DeepTAM visual tracking and mapping in int8 fixed point (command, library, models)")
set(CPACK_PACKAGE_DESCRIPTION
    "The deeptam command (run, bench, info ...), the static library libdeeptam.a with its headers\n\
and CMake config (find_package(deeptam)), the V4L2 / libcamera frame sources, and the shipped\n\
int8 models deeptam-edge and deeptam-full with their model cards.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_OUTPUT_FILE_PREFIX ${PROJECT_BINARY_DIR}/packages)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # deeptam_VERSION_ARCH.deb
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${DEEPTAM_DEB_ARCH})
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS OFF)
include(CPack)
