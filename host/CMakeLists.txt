# host/: code that runs beside the library on a desktop or a board's OS, and may allocate, throw
# and use threads: result files and JSON (io/), dataset playback (dataset/), trajectory and depth
# metrics (eval/),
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

# io/json_out: the layout and numbers of the JSON the commands print (cli/, bench/, quant/'s
# reports). Compiled with exceptions, as its users are: nlohmann-json's inline code must be the
# same in every object file.
find_package(nlohmann_json 3 REQUIRED)
add_library(deeptam_json STATIC ${CMAKE_CURRENT_SOURCE_DIR}/io/json_out.cc)
target_include_directories(deeptam_json PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(deeptam_json PUBLIC nlohmann_json::nlohmann_json)
deeptam_set_warnings(deeptam_json)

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

  # Evaluation against ground truth: trajectory (ATE, RPE, drift) and depth metrics, and their
  # JSON (built with exceptions, as deeptam_json is).
  file(GLOB eval_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cc)
  add_library(deeptam_eval STATIC ${eval_srcs})
  target_include_directories(deeptam_eval PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include>)
  target_link_libraries(deeptam_eval PUBLIC deeptam_dataset deeptam_json)
  deeptam_set_warnings(deeptam_eval)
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
