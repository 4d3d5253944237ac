# libdeeptam: one OBJECT library per folder, combined into the static library `deeptam`.
# Sources are globbed per folder (CONFIGURE_DEPENDS) so a new kernel file needs no CMake edit.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

function(deeptam_lib_folder target folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cc)
  add_library(${target} OBJECT ${srcs})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  target_link_libraries(${target} PUBLIC Eigen3::Eigen)
  deeptam_embedded_flags(${target})
endfunction()

deeptam_lib_folder(deeptam_core core)
deeptam_lib_folder(deeptam_kernels kernels)
set(DEEPTAM_LIB_OBJECT_TARGETS deeptam_core deeptam_kernels)
target_compile_options(deeptam_core PRIVATE -ffp-contract=off)     # see below
target_compile_options(deeptam_kernels PRIVATE -ffp-contract=off)
foreach(folder geometry tracking mapping system)
  file(GLOB probe CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cc)
  if(probe)
    deeptam_lib_folder(deeptam_${folder} ${folder})
    # Same float results on every target: no FMA contraction (aarch64 GCC fuses a*b+c by
    # default, x86-64 baseline cannot; docs/reliability.md). Eigen's NEON packets still use
    # explicit vfmaq (pmadd), which this flag cannot remove: see the determinism script.
    target_compile_options(deeptam_${folder} PRIVATE -ffp-contract=off)
    list(APPEND DEEPTAM_LIB_OBJECT_TARGETS deeptam_${folder})
  endif()
endforeach()
set(DEEPTAM_LIB_OBJECT_TARGETS ${DEEPTAM_LIB_OBJECT_TARGETS} PARENT_SCOPE)

# The product. ports/ adds its objects (CPU dispatch, ISA kernels) to it.
add_library(deeptam STATIC)
add_library(deeptam::deeptam ALIAS deeptam)
foreach(t ${DEEPTAM_LIB_OBJECT_TARGETS})
  target_sources(deeptam PRIVATE $<TARGET_OBJECTS:${t}>)
endforeach()
target_include_directories(deeptam PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(deeptam PUBLIC Eigen3::Eigen)
set_target_properties(deeptam PROPERTIES LINKER_LANGUAGE CXX)
