# libdeeptam: one OBJECT library per folder, combined into the static library `deeptam`.
# Sources are globbed per folder (CONFIGURE_DEPENDS) so a new kernel file needs no CMake edit.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)  # ports/cpu/thread_pool.cc (WorkerPool)
# Eigen's scalar code on every target: its NEON packets fuse with explicit vfmaq (pmadd) and its
# SSE and NEON reductions sum in different orders, so vectorized Eigen gives poses that differ
# in the last bit between x86 and ARM. The poses are a few 3x3/4x4 products per frame, so the
# scalar code costs nothing measurable. PUBLIC: it changes Eigen's alignment (ABI), so every
# user of the library must see it.
set(DEEPTAM_EIGEN_DEFINITIONS EIGEN_DONT_VECTORIZE)

function(deeptam_lib_folder target folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cc)
  add_library(${target} OBJECT ${srcs})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  target_link_libraries(${target} PUBLIC Eigen3::Eigen)
  target_compile_definitions(${target} PUBLIC ${DEEPTAM_EIGEN_DEFINITIONS})
  deeptam_embedded_flags(${target})
endfunction()

deeptam_lib_folder(deeptam_core core)
deeptam_lib_folder(deeptam_kernels kernels)
deeptam_lib_folder(deeptam_ops ops)
set(DEEPTAM_LIB_OBJECT_TARGETS deeptam_core deeptam_kernels deeptam_ops)
foreach(folder geometry tracking mapping system)
  file(GLOB probe CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cc)
  if(probe)
    deeptam_lib_folder(deeptam_${folder} ${folder})
    list(APPEND DEEPTAM_LIB_OBJECT_TARGETS deeptam_${folder})
  endif()
endforeach()
# No code reads the floating-point exception flags. Without the assumption that a float compare
# or division may trap, the compiler if-converts and vectorizes the branch-free loops of the
# geometry (transfer_keyframe_project). It changes no value (unlike -ffast-math's flags).
target_compile_options(deeptam_geometry PRIVATE -fno-trapping-math)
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
target_link_libraries(deeptam PUBLIC Eigen3::Eigen Threads::Threads)
target_compile_definitions(deeptam PUBLIC ${DEEPTAM_EIGEN_DEFINITIONS})
set_target_properties(deeptam PROPERTIES LINKER_LANGUAGE CXX)
