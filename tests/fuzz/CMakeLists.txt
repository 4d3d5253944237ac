# Fuzzing of the .dtq reader.
#  - dtq_fuzz_seeds: writes the seed corpus (tests/fuzz/corpus/dtq_reader_fuzz) from
#    tests/support/model_fixtures.
#  - dtq_reader_fuzz: libFuzzer target, only with DEEPTAM_BUILD_FUZZERS=ON and clang. The reader
#    sources are compiled into it directly so they carry the fuzzer's coverage instrumentation.
#  - CTest `dtq_reader_fuzz` (label fuzz) runs it for DEEPTAM_FUZZ_SECONDS on a copy of the corpus.
add_executable(dtq_fuzz_seeds dtq_fuzz_seeds.cc)
target_link_libraries(dtq_fuzz_seeds PRIVATE deeptam_test_support)
target_compile_definitions(dtq_fuzz_seeds PRIVATE DEEPTAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(NOT DEEPTAM_BUILD_FUZZERS)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "deeptam: DEEPTAM_BUILD_FUZZERS needs clang (have ${CMAKE_CXX_COMPILER_ID}); skipping fuzzers")
  return()
endif()

set(DEEPTAM_FUZZ_SECONDS 30 CACHE STRING "Seconds each fuzz CTest entry runs")
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)

# The op checks live in the op files, which also register their reference kernels.
file(GLOB dtq_op_srcs ${PROJECT_SOURCE_DIR}/lib/ops/*.cc ${PROJECT_SOURCE_DIR}/lib/kernels/*.cc)
add_executable(dtq_reader_fuzz
  dtq_reader_fuzz.cc
  ${dtq_op_srcs}
  ${PROJECT_SOURCE_DIR}/lib/core/model.cc
  ${PROJECT_SOURCE_DIR}/lib/core/op_validate.cc
  ${PROJECT_SOURCE_DIR}/lib/core/crc32.cc
  ${PROJECT_SOURCE_DIR}/lib/core/error.cc
  ${PROJECT_SOURCE_DIR}/lib/core/names.cc)
target_include_directories(dtq_reader_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/lib/include ${PROJECT_SOURCE_DIR})
find_package(Eigen3 3.3 REQUIRED NO_MODULE)  # the cost-volume row reference kernel's vectors
target_link_libraries(dtq_reader_fuzz PRIVATE Eigen3::Eigen)
target_compile_definitions(dtq_reader_fuzz PRIVATE EIGEN_DONT_VECTORIZE)
target_compile_options(dtq_reader_fuzz PRIVATE ${fuzz_flags} $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions>)
target_link_options(dtq_reader_fuzz PRIVATE ${fuzz_flags})
deeptam_set_warnings(dtq_reader_fuzz)

# libFuzzer adds new inputs to its first corpus directory: keep that one in the build tree.
set(work_corpus ${CMAKE_CURRENT_BINARY_DIR}/dtq_reader_corpus)
file(MAKE_DIRECTORY ${work_corpus})
add_test(NAME dtq_reader_fuzz
         COMMAND dtq_reader_fuzz -max_total_time=${DEEPTAM_FUZZ_SECONDS} -timeout=10
                 -rss_limit_mb=2048 -print_final_stats=1
                 ${work_corpus} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/dtq_reader_fuzz)
math(EXPR fuzz_timeout "${DEEPTAM_FUZZ_SECONDS} + 120")
set_tests_properties(dtq_reader_fuzz PROPERTIES LABELS fuzz TIMEOUT ${fuzz_timeout})

# Fuzzing of the TensorFlow checkpoint .index parser (quant/tf_checkpoint.cc, compiled in for
# coverage), seeded with the .index files of shared/data/tf_checkpoints when present.
find_library(DEEPTAM_FUZZ_SNAPPY_LIBRARY snappy REQUIRED)
add_executable(tf_index_fuzz tf_index_fuzz.cc ${PROJECT_SOURCE_DIR}/quant/tf_checkpoint.cc)
target_include_directories(tf_index_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/lib/include ${PROJECT_SOURCE_DIR})
target_compile_options(tf_index_fuzz PRIVATE ${fuzz_flags})
target_link_options(tf_index_fuzz PRIVATE ${fuzz_flags})
target_link_libraries(tf_index_fuzz PRIVATE ${DEEPTAM_FUZZ_SNAPPY_LIBRARY})
deeptam_set_warnings(tf_index_fuzz)
set(tf_work_corpus ${CMAKE_CURRENT_BINARY_DIR}/tf_index_corpus)
file(MAKE_DIRECTORY ${tf_work_corpus})
file(GLOB_RECURSE tf_seeds ${PROJECT_SOURCE_DIR}/../shared/data/tf_checkpoints/*.index)
foreach(seed ${tf_seeds})
  string(MD5 seed_name "${seed}")
  configure_file(${seed} ${tf_work_corpus}/seed-${seed_name} COPYONLY)
endforeach()
add_test(NAME tf_index_fuzz
         COMMAND tf_index_fuzz -max_total_time=${DEEPTAM_FUZZ_SECONDS} -timeout=10
                 -rss_limit_mb=2048 -print_final_stats=1 ${tf_work_corpus})
set_tests_properties(tf_index_fuzz PROPERTIES LABELS fuzz TIMEOUT ${fuzz_timeout})

# deeptam_add_fuzzer(<name> SOURCES <files compiled with coverage> [LIBS <libraries>]): a
# libFuzzer target tests/fuzz/<name>.cc, seeded from the committed tests/fuzz/corpus/<name>/, and
# its CTest entry (label fuzz, DEEPTAM_FUZZ_SECONDS). libFuzzer writes new inputs into the first
# corpus directory, a copy in the build tree; the committed seeds stay untouched.
set(deeptam_fuzzers dtq_reader_fuzz tf_index_fuzz)
function(deeptam_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${name}.cc ${F_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib/include ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${fuzz_flags})
  target_link_options(${name} PRIVATE ${fuzz_flags})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  deeptam_set_warnings(${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus)
  file(MAKE_DIRECTORY ${work})
  add_test(NAME ${name}
           COMMAND ${name} -max_total_time=${DEEPTAM_FUZZ_SECONDS} -timeout=10
                   -rss_limit_mb=2048 -print_final_stats=1
                   ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT ${fuzz_timeout})
  set(deeptam_fuzzers ${deeptam_fuzzers} ${name} PARENT_SCOPE)
endfunction()

# .npz / .npy reader (quant/npz_reader.cc), seeded with small numpy.savez / savez_compressed files.
find_package(ZLIB REQUIRED)
deeptam_add_fuzzer(npz_fuzz SOURCES ${PROJECT_SOURCE_DIR}/quant/npz_reader.cc LIBS ZLIB::ZLIB)

# Image decoding (host/io/image_io.cc over libpng / libjpeg), seeded with small
# PNGs (RGB, palette, grey 8/16-bit, interlaced, alpha) and JPEGs (baseline, progressive, grey).
find_package(PNG)
find_package(JPEG)
if(PNG_FOUND AND JPEG_FOUND)
  deeptam_add_fuzzer(image_decode_fuzz
    SOURCES ${PROJECT_SOURCE_DIR}/host/io/image_io.cc
            ${PROJECT_SOURCE_DIR}/host/io/durable_file.cc  # image_io's PNG writer
    LIBS PNG::PNG JPEG::JPEG)
endif()

# TUM / 7-Scenes text files (index, associations, trajectory, intrinsics, pose, camera matrix):
# the parser sources are compiled in; geometry and image decoding come from the libraries.
if(TARGET deeptam_synthetic)
  set(dataset_dir ${PROJECT_SOURCE_DIR}/host/dataset)
  deeptam_add_fuzzer(dataset_text_fuzz
    SOURCES ${dataset_dir}/text_file.cc ${dataset_dir}/calibration_io.cc
            ${dataset_dir}/trajectory.cc ${dataset_dir}/dataset_source.cc
    LIBS deeptam_synthetic)
  target_compile_options(dataset_text_fuzz PRIVATE -fno-exceptions)
endif()

# Camera frame conversion (ports/capture/v4l2/pixel_convert.cc: YUYV, UYVY, NV12, RGB, grey,
# MJPEG), where the V4L2 source exists; seeded with one small frame per format.
set(pixel_convert ${PROJECT_SOURCE_DIR}/ports/capture/v4l2/pixel_convert.cc)
if(EXISTS ${pixel_convert} AND PNG_FOUND AND JPEG_FOUND)
  deeptam_add_fuzzer(v4l2_convert_fuzz SOURCES ${pixel_convert} LIBS JPEG::JPEG)
  target_compile_definitions(v4l2_convert_fuzz PRIVATE DEEPTAM_HAVE_JPEG=1)
endif()

# Every fuzz target, for scripts/test.sh (`--target deeptam_fuzzers`).
add_custom_target(deeptam_fuzzers DEPENDS ${deeptam_fuzzers})
