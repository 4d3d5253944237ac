# deeptam_bench_layers: the layer-benchmark library shared by `deeptam bench --layers`
# (cli/cmd_bench.cc) and deeptam_kernels_bench: DeepTAM layer shapes (quant/'s graph builders),
# median timing, the per-path int8 peak loops, memcpy bandwidth, and the optional in-process
# peers oneDNN (Debian libdnnl-dev) and XNNPACK (libxnnpack-dev + libpthreadpool-dev).
add_library(deeptam_bench_layers STATIC layer_bench.cc e2e_bench.cc)
target_include_directories(deeptam_bench_layers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(deeptam_bench_layers PUBLIC deeptam deeptam_quant PRIVATE deeptam_json)
deeptam_set_warnings(deeptam_bench_layers)
if(DEEPTAM_ARCH STREQUAL "x86_64")
  # Inline-asm peak loops of the AVX2 / SSE4.1 paths (run only when the host has the path).
  target_sources(deeptam_bench_layers PRIVATE peak_x86.cc)
  if(DEEPTAM_ENABLE_AVX512VNNI)
    add_library(deeptam_bench_peak_avx512vnni OBJECT peak_avx512vnni.cc)
    target_compile_options(deeptam_bench_peak_avx512vnni PRIVATE ${DEEPTAM_AVX512VNNI_FLAGS})
    target_sources(deeptam_bench_layers PRIVATE $<TARGET_OBJECTS:deeptam_bench_peak_avx512vnni>)
    target_compile_definitions(deeptam_bench_layers PRIVATE DEEPTAM_BENCH_HAVE_AVX512VNNI=1)
  endif()
else()
  target_sources(deeptam_bench_layers PRIVATE peak_stub.cc)
endif()

find_package(dnnl CONFIG QUIET)
find_library(DEEPTAM_GOMP_LIB NAMES gomp libgomp.so.1)
if(dnnl_FOUND AND DEEPTAM_GOMP_LIB)
  target_sources(deeptam_bench_layers PRIVATE peer_onednn.cc)
  target_link_libraries(deeptam_bench_layers PRIVATE DNNL::dnnl ${DEEPTAM_GOMP_LIB})
  target_compile_definitions(deeptam_bench_layers PRIVATE DEEPTAM_BENCH_HAVE_ONEDNN=1)
  message(STATUS "deeptam: bench peer oneDNN ${dnnl_VERSION}: ON")
else()
  message(STATUS "deeptam: bench peer oneDNN: OFF (apt-get install libdnnl-dev)")
endif()
find_path(DEEPTAM_XNNPACK_INCLUDE xnnpack.h)
find_library(DEEPTAM_XNNPACK_LIB XNNPACK)
find_library(DEEPTAM_PTHREADPOOL_LIB pthreadpool)
if(DEEPTAM_XNNPACK_INCLUDE AND DEEPTAM_XNNPACK_LIB AND DEEPTAM_PTHREADPOOL_LIB)
  target_sources(deeptam_bench_layers PRIVATE peer_xnnpack.cc)
  target_include_directories(deeptam_bench_layers PRIVATE ${DEEPTAM_XNNPACK_INCLUDE})
  target_link_libraries(deeptam_bench_layers PRIVATE ${DEEPTAM_XNNPACK_LIB} ${DEEPTAM_PTHREADPOOL_LIB})
  target_compile_definitions(deeptam_bench_layers PRIVATE DEEPTAM_BENCH_HAVE_XNNPACK=1)
  message(STATUS "deeptam: bench peer XNNPACK: ON")
else()
  message(STATUS "deeptam: bench peer XNNPACK: OFF (apt-get install libxnnpack-dev libpthreadpool-dev)")
endif()

# `deeptam bench` (cli/cmd_bench.cc, compiled into deeptam_cli by cli/'s glob) needs it.
if(TARGET deeptam_cli)
  target_link_libraries(deeptam_cli PRIVATE deeptam_bench_layers deeptam_perf_model)
endif()

# The optional cv::rgbd odometry peer (docs/opencv.md), with OpenCV contrib's rgbd module.
if(DEEPTAM_HAVE_OPENCV_RGBD AND DEEPTAM_HAVE_OPENCV_IMGPROC AND TARGET deeptam_dataset)
  add_subdirectory(peers)
endif()

# deeptam_kernels_bench: Google Benchmark of every compiled path per layer (built only when
# Google Benchmark is found).
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "deeptam: Google Benchmark not found; deeptam_kernels_bench is not built")
  return()
endif()
add_executable(deeptam_kernels_bench kernels_bench.cc)
target_link_libraries(deeptam_kernels_bench PRIVATE deeptam_bench_layers benchmark::benchmark)
deeptam_set_warnings(deeptam_kernels_bench)
# deeptam_mapping_bench: cost rows of the reduced cost-volume configurations (docs/mapping.md).
# On AVX2 builds it also times the pre-#25 cost volume (bench/cost_volume_old/) in the same run.
add_executable(deeptam_mapping_bench cost_volume_bench.cc)
target_link_libraries(deeptam_mapping_bench PRIVATE deeptam benchmark::benchmark)
target_include_directories(deeptam_mapping_bench PRIVATE ${PROJECT_SOURCE_DIR})
if(DEEPTAM_ENABLE_AVX2)
  target_sources(deeptam_mapping_bench PRIVATE cost_volume_old/cost_volume_old.cc
                 cost_volume_old/cost_volume_old_avx2.cc)
  set_source_files_properties(cost_volume_old/cost_volume_old_avx2.cc PROPERTIES
                              COMPILE_OPTIONS "${DEEPTAM_AVX2_FLAGS}")
  target_compile_definitions(deeptam_mapping_bench PRIVATE DEEPTAM_BENCH_OLD_COST_VOLUME=1)
endif()
deeptam_set_warnings(deeptam_mapping_bench)
# deeptam_tracking_input_bench: a tracking frame's work outside the networks, per level (the
# host calibration of host/perf_model's tracking_input_cycles).
add_executable(deeptam_tracking_input_bench tracking_input_bench.cc)
target_link_libraries(deeptam_tracking_input_bench PRIVATE deeptam benchmark::benchmark)
deeptam_set_warnings(deeptam_tracking_input_bench)

# deeptam_render_bench: Google Benchmark of the synthetic renderer (host/synthetic/).
if(TARGET deeptam_synthetic)
  add_executable(deeptam_render_bench render_bench.cc)
  target_link_libraries(deeptam_render_bench PRIVATE deeptam_synthetic benchmark::benchmark)
  set_target_properties(deeptam_render_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  deeptam_set_warnings(deeptam_render_bench)
endif()
