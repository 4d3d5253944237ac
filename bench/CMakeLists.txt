# deeptam_kernels_bench: Google Benchmark of the s8 conv / tconv / fc kernels of every compiled
# path on the DeepTAM layer shapes (taken from quant/'s graph builders), single thread, with the
# machine's vpdpbusd peak measured in the same run. Built only when Google Benchmark is found.
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "deeptam: Google Benchmark not found; deeptam_kernels_bench is not built")
  return()
endif()
add_executable(deeptam_kernels_bench kernels_bench.cc)
target_include_directories(deeptam_kernels_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(deeptam_kernels_bench PRIVATE deeptam deeptam_quant benchmark::benchmark)
deeptam_set_warnings(deeptam_kernels_bench)
# deeptam_mapping_bench: cost rows of the reduced cost-volume configurations (issue 6; the
# source lives with the mapping tests).
add_executable(deeptam_mapping_bench ${PROJECT_SOURCE_DIR}/tests/mapping/cost_volume_bench.cc)
target_link_libraries(deeptam_mapping_bench PRIVATE deeptam benchmark::benchmark)
deeptam_set_warnings(deeptam_mapping_bench)
if(DEEPTAM_ENABLE_AVX512VNNI)
  # The peak loop is the only ISA-specific code here; it runs only when the host has the path.
  add_library(deeptam_bench_peak_avx512vnni OBJECT peak_avx512vnni.cc)
  target_compile_options(deeptam_bench_peak_avx512vnni PRIVATE ${DEEPTAM_AVX512VNNI_FLAGS})
  target_sources(deeptam_kernels_bench PRIVATE $<TARGET_OBJECTS:deeptam_bench_peak_avx512vnni>)
  target_compile_definitions(deeptam_kernels_bench PRIVATE DEEPTAM_BENCH_HAVE_AVX512VNNI=1)
endif()
