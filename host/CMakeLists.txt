# host/: code that runs beside the library on a desktop or a board's OS, and may allocate, throw
# and use threads: result files (io/), dataset playback (dataset/), trajectory metrics (eval/),
# the synthetic renderer (synthetic/), a simulated V4L2 driver (v4l2_sim/) and the board
# performance model (perf_model/).
# The library (lib/) and the board code (ports/) never include it (tests/repo/layering_test.py).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PNG)
find_package(JPEG)
find_package(Threads REQUIRED)

function(deeptam_host_library target)
  add_library(${target} STATIC ${ARGN})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include>)
  deeptam_embedded_flags(${target})
endfunction()

# io/: files that are never half written (atomic whole-file writes, whole-line appends) for
# everything that writes results, and PNG/JPEG images (when libpng and libjpeg are found).
deeptam_host_library(deeptam_io ${CMAKE_CURRENT_SOURCE_DIR}/io/durable_file.cc)
if(PNG_FOUND AND JPEG_FOUND)
  target_sources(deeptam_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/io/image_io.cc)
  target_link_libraries(deeptam_io PUBLIC deeptam PRIVATE PNG::PNG JPEG::JPEG)

  file(GLOB synthetic_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/synthetic/*.cc)
  deeptam_host_library(deeptam_synthetic ${synthetic_srcs})
  target_link_libraries(deeptam_synthetic PUBLIC Eigen3::Eigen deeptam deeptam_io
                        PRIVATE Threads::Threads)

  # Playback of TUM RGB-D / 7-Scenes folders as a FrameSource, and trajectory files.
  file(GLOB dataset_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dataset/*.cc)
  deeptam_host_library(deeptam_dataset ${dataset_srcs})
  target_link_libraries(deeptam_dataset PUBLIC deeptam_synthetic)

  # Trajectory metrics (ATE, RPE, drift) against ground truth.
  deeptam_host_library(deeptam_eval ${CMAKE_CURRENT_SOURCE_DIR}/eval/trajectory_eval.cc)
  target_link_libraries(deeptam_eval PUBLIC deeptam_dataset)
else()
  message(STATUS "deeptam: libpng or libjpeg not found; the synthetic renderer is not built")
endif()

# v4l2_sim/: a simulated V4L2 driver behind the camera source's syscall table, for the tests and
# fuzzers (not installed).
if(TARGET deeptam_capture_v4l2)
  deeptam_host_library(deeptam_capture_v4l2_sim ${CMAKE_CURRENT_SOURCE_DIR}/v4l2_sim/sim_driver.cc)
  target_link_libraries(deeptam_capture_v4l2_sim PUBLIC deeptam_capture_v4l2)
endif()

# perf_model/: the ARM performance model of `deeptam bench --project`, `deeptam simulate` and
# examples/simulate_board.cc (docs/performance-arm.md).
deeptam_host_library(deeptam_perf_model ${CMAKE_CURRENT_SOURCE_DIR}/perf_model/perf_model.cc)
target_link_libraries(deeptam_perf_model PUBLIC deeptam)
