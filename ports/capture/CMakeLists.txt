# ports/capture: frame sources. synthetic/ is the renderer (training data, tests, demo).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PNG)
find_package(JPEG)
find_package(Threads REQUIRED)

if(PNG_FOUND AND JPEG_FOUND)
  file(GLOB synthetic_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/synthetic/*.cc)
  add_library(deeptam_capture_synthetic STATIC ${synthetic_srcs})
  add_library(deeptam::capture_synthetic ALIAS deeptam_capture_synthetic)
  target_include_directories(deeptam_capture_synthetic PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include>)
  target_link_libraries(deeptam_capture_synthetic PUBLIC Eigen3::Eigen deeptam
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
