# Every tests/<label>/*_test.cc is one GoogleTest executable, registered with CTest under the
# label <label> (unit, kernels, golden, data, fuzz, ...). Helpers shared by tests live in
# tests/support/.

# Test code is mostly glue around the library, which keeps the preset's optimisation: at -O1
# the test files (the largest part of a build) take about 30 % less compile time than at -O3,
# and the gtest binaries run within 3 % of their -O3 time (docs/reliability.md, CI time).
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O1)
endif()
if(CMAKE_CROSSCOMPILING OR DEEPTAM_SANITIZE)
  # Cross builds (and sanitizer builds) compile GoogleTest from Debian's sources.
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
  add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
  set(DEEPTAM_GTEST_MAIN GTest::gtest_main)
  if(NOT TARGET GTest::gtest_main)
    add_library(GTest::gtest_main ALIAS gtest_main)
    add_library(GTest::gtest ALIAS gtest)
  endif()
else()
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

file(GLOB support_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cc)
add_library(deeptam_test_support STATIC ${support_srcs} ${CMAKE_CURRENT_SOURCE_DIR}/support/empty.cc)
target_include_directories(deeptam_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(deeptam_test_support PUBLIC deeptam deeptam_quant GTest::gtest)

set(DEEPTAM_DATA_DIR_DEFAULT ${PROJECT_SOURCE_DIR}/../shared/data)

# deeptam_add_test_dir(<label>): one executable per *_test.cc in tests/<label>/.
# Tests that need quant/'s weight readers (left out of cross builds without target zlib/snappy).
set(DEEPTAM_READER_TESTS npz_reader_test tf_checkpoint_test weight_sources_test deeptam_graphs_test
    original_golden_test exec_test original_weights_test
    fixtures_test model_errors_test)

# quant_accuracy_test's checks share two float32 runs (one per subsequence, minutes each), computed
# once per process: each group of checks (a gtest filter) is one CTest test, so each run happens
# once. COST: the two longest tests of the suite start first under ctest -j.
function(deeptam_add_quant_test_group suffix filter)
  add_test(NAME QuantAccuracy.${suffix} COMMAND quant_accuracy_test --gtest_filter=${filter})
  set_tests_properties(QuantAccuracy.${suffix} PROPERTIES LABELS quant COST 1000
                       SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endfunction()

function(deeptam_add_test_dir label)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*_test.cc)
  foreach(src ${tests})
    get_filename_component(name ${src} NAME_WE)
    if(NOT DEEPTAM_HAVE_WEIGHT_READERS AND name IN_LIST DEEPTAM_READER_TESTS)
      continue()
    endif()
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE deeptam_test_support GTest::gtest_main ${ARGN})
    target_compile_definitions(${name} PRIVATE
      DEEPTAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      DEEPTAM_DATA_DIR_DEFAULT="${DEEPTAM_DATA_DIR_DEFAULT}")
    if(NOT name STREQUAL "quant_accuracy_test")  # registered below, in groups
      gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 120)
    endif()
  endforeach()
endfunction()

foreach(label core kernels quant golden geometry)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${label})
    deeptam_add_test_dir(${label})
  endif()
endforeach()
# The rooms' dependency rules (docs/architecture.md): include and link lines of the tree.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  add_test(NAME repo.layering COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/repo/layering_test.py ${PROJECT_SOURCE_DIR})
  add_test(NAME repo.layering_self_test COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/repo/layering_test.py --self-test)
  # Function size and one-copy helpers (issue #24 acceptance 4), and the include-guard rule.
  add_test(NAME repo.function_length COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/repo/function_length_test.py ${PROJECT_SOURCE_DIR})
  add_test(NAME repo.function_length_self_test COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/repo/function_length_test.py --self-test)
  add_test(NAME repo.include_guards COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/repo/include_guard_test.py ${PROJECT_SOURCE_DIR})
  add_test(NAME repo.include_guards_self_test COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/repo/include_guard_test.py --self-test)
  # The same rule at symbol level: lib/ objects take from ports/ only the dispatch.h entry points.
  add_test(NAME repo.symbols COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/repo/symbols_test.py ${CMAKE_NM} ${CMAKE_BINARY_DIR})
  add_test(NAME repo.symbols_self_test COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/repo/symbols_test.py --self-test ${CMAKE_NM}
           ${CMAKE_CXX_COMPILER})
  set_tests_properties(repo.layering repo.layering_self_test repo.function_length
                       repo.function_length_self_test repo.include_guards
                       repo.include_guards_self_test repo.symbols repo.symbols_self_test
                       PROPERTIES LABELS repo)
endif()

# Tests that run the `deeptam` command (the original-graph goldens convert with it).
function(deeptam_test_uses_cli name)
  if(TARGET ${name})
    if(TARGET deeptam_cli)
      add_dependencies(${name} deeptam_cli)
      target_compile_definitions(${name} PRIVATE DEEPTAM_CLI_PATH="$<TARGET_FILE:deeptam_cli>")
    else()
      set_target_properties(${name} PROPERTIES EXCLUDE_FROM_ALL ON)
    endif()
  endif()
endfunction()
deeptam_test_uses_cli(original_golden_test)
if(TARGET deeptam_synthetic)
  deeptam_add_test_dir(capture deeptam_synthetic)
  # Camera sources: the V4L2 test drives the simulated driver; libcamera_test needs libcamera.
  if(TARGET v4l2_test)
    if(TARGET deeptam_capture_v4l2_sim)
      find_package(JPEG REQUIRED)  # the capture tests exist only with libjpeg (the renderer)
      target_link_libraries(v4l2_test PRIVATE deeptam_capture_v4l2_sim JPEG::JPEG)
    else()
      set_target_properties(v4l2_test PROPERTIES EXCLUDE_FROM_ALL ON)
    endif()
  endif()
  if(TARGET libcamera_test AND TARGET deeptam_capture_libcamera)
    target_link_libraries(libcamera_test PRIVATE deeptam_capture_libcamera)
    target_compile_definitions(libcamera_test PRIVATE DEEPTAM_HAVE_LIBCAMERA=1)
  endif()
  deeptam_add_test_dir(mapping deeptam_synthetic)
  deeptam_add_test_dir(tracking deeptam_synthetic)
  deeptam_add_test_dir(system deeptam_synthetic)
endif()
# The quantization accuracy test (tests/quant) reads sequences through host/dataset.
if(TARGET quant_accuracy_test)
  if(TARGET deeptam_dataset)
    target_link_libraries(quant_accuracy_test PRIVATE deeptam_eval)
    deeptam_add_quant_test_group(Shipped "QuantAccuracy.Shipped*")
    deeptam_add_quant_test_group(Pipeline "-QuantAccuracy.Shipped*")
  else()
    set_target_properties(quant_accuracy_test PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
endif()
if(TARGET deeptam_dataset)
  deeptam_add_test_dir(data deeptam_dataset)
  deeptam_add_test_dir(cli deeptam_eval)
  deeptam_test_uses_cli(exec_test)
  # `deeptam run` and `deeptam simulate` JSON with odd strings and numbers (parsed here).
  deeptam_test_uses_cli(json_printers_test)
  if(TARGET json_printers_test)
    find_package(nlohmann_json REQUIRED)
    target_link_libraries(json_printers_test PRIVATE nlohmann_json::nlohmann_json)
  endif()
  deeptam_test_uses_cli(json_reports_test)
  # Minutes-long end-to-end runs (label long): scripts/long-tests.sh, not the CI preset.
  deeptam_add_test_dir(long deeptam_dataset)
  deeptam_test_uses_cli(original_weights_test)
  # The ARM performance model (host/perf_model/).
  if(TARGET perf_model_test)
    if(TARGET deeptam_perf_model)
      target_link_libraries(perf_model_test PRIVATE deeptam_perf_model)
    else()
      set_target_properties(perf_model_test PROPERTIES EXCLUDE_FROM_ALL ON)
    endif()
  endif()
  # The bad-input catalogue: tests/errors/*_test.cc, and the docs/errors.md freshness check.
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/errors)
    deeptam_add_test_dir(errors deeptam_dataset)
    add_subdirectory(errors)
  endif()
endif()
# The optional cv::Mat adapter (ports/opencv, label capture): only when OpenCV core is found.
if(TARGET deeptam_opencv AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/opencv/CMakeLists.txt)
  add_subdirectory(opencv)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/package/CMakeLists.txt)
  add_subdirectory(package)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/reliability/CMakeLists.txt)
  add_subdirectory(reliability)  # soak / determinism driver (scripts/), not a ctest
endif()

# The training code's tests (train/tests, run as modules of the train package from the repository
# root): Debian's Python, which has python3-torch.
set(DEEPTAM_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with torch and numpy for train")
if(NOT CMAKE_CROSSCOMPILING AND NOT DEEPTAM_SANITIZE AND EXISTS ${DEEPTAM_PYTHON}
   AND EXISTS ${PROJECT_SOURCE_DIR}/train/tests/test_deeptam_nets.py)
  add_test(NAME python_twins
           COMMAND ${DEEPTAM_PYTHON} -m unittest -v train.tests.test_deeptam_nets
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_twins PROPERTIES LABELS python TIMEOUT 600
                       ENVIRONMENT "OMP_NUM_THREADS=2;PYTHONDONTWRITEBYTECODE=1")
  # the synthetic training mix (depth sensors x motion profiles) and the cache's guard
  add_test(NAME python_training_mix
           COMMAND ${DEEPTAM_PYTHON} -m unittest -v train.tests.test_tracking_data.MixTest
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_training_mix PROPERTIES LABELS python TIMEOUT 120
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
  # mapping targets: the exact depth of a cache rendered with depth sensor models (renders: deeptam_py)
  if(TARGET deeptam_py)
    add_test(NAME python_exact_depth
             COMMAND ${DEEPTAM_PYTHON} -m unittest -v train.tests.test_tracking_data.ExactDepthTest
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(python_exact_depth PROPERTIES LABELS python TIMEOUT 300
                         ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;DEEPTAM_PY_DIR=$<TARGET_FILE_DIR:deeptam_py>")
  endif()
  # mapping training data/losses/export: needs this build's deeptam_py (cost volumes) and CLI (convert)
  if(TARGET deeptam_py AND TARGET deeptam_cli AND EXISTS ${PROJECT_SOURCE_DIR}/train/tests/test_mapping.py)
    add_test(NAME python_mapping_training
             COMMAND ${DEEPTAM_PYTHON} -m unittest -v train.tests.test_mapping
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(python_mapping_training PROPERTIES LABELS python TIMEOUT 1500
                         ENVIRONMENT "OMP_NUM_THREADS=2;PYTHONDONTWRITEBYTECODE=1;DEEPTAM_PY_DIR=$<TARGET_FILE_DIR:deeptam_py>;DEEPTAM_CLI=$<TARGET_FILE:deeptam_cli>")
  endif()
  # fake quantization in the twins, bit-exact against the C++ int8 executor (deeptam_py.quant)
  if(TARGET deeptam_py AND EXISTS ${PROJECT_SOURCE_DIR}/train/tests/test_fakequant.py)
    add_test(NAME python_fakequant
             COMMAND ${DEEPTAM_PYTHON} -m unittest -v train.tests.test_fakequant
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(python_fakequant PROPERTIES LABELS "python;quant" TIMEOUT 600
                         ENVIRONMENT "OMP_NUM_THREADS=2;PYTHONDONTWRITEBYTECODE=1;DEEPTAM_PY_DIR=$<TARGET_FILE_DIR:deeptam_py>")
  endif()
endif()

# examples/full_loop.cc writes what `deeptam run` writes (tests/examples/full_loop_test.py): on a
# rendered sequence, and on 7-Scenes frames when DEEPTAM_DATA_DIR has them.
if(NOT CMAKE_CROSSCOMPILING AND NOT DEEPTAM_SANITIZE AND TARGET example_full_loop
   AND TARGET deeptam_cli AND EXISTS ${DEEPTAM_PYTHON})
  add_test(NAME examples.full_loop
           COMMAND ${DEEPTAM_PYTHON} -m unittest -v full_loop_test.Rendered
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/examples)
  add_test(NAME data.examples_full_loop
           COMMAND ${DEEPTAM_PYTHON} -m unittest -v full_loop_test.Kitchen
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/examples)
  set_tests_properties(examples.full_loop data.examples_full_loop PROPERTIES TIMEOUT 900
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;DEEPTAM_CLI=$<TARGET_FILE:deeptam_cli>;DEEPTAM_EXAMPLE=$<TARGET_FILE:example_full_loop>")
  set_tests_properties(examples.full_loop PROPERTIES LABELS examples)
  set_tests_properties(data.examples_full_loop PROPERTIES LABELS data
                       SKIP_REGULAR_EXPRESSION "skipped 'needs")
endif()

# `deeptam run` writes as it goes (issue #22): stops by signal, bad frames, a full disk
# (tests/cli/run_outputs_test.py), and a short form of the SIGKILL test whose long form
# (50 kills) is scripts/long-tests.sh's `kill` stage.
if(NOT CMAKE_CROSSCOMPILING AND NOT DEEPTAM_SANITIZE AND TARGET deeptam_cli AND EXISTS ${DEEPTAM_PYTHON})
  add_test(NAME cli.run_outputs
           COMMAND ${DEEPTAM_PYTHON} -m unittest -v run_outputs_test.RunOutputs
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/cli)
  add_test(NAME cli.background_mapping
           COMMAND ${DEEPTAM_PYTHON} -m unittest -v background_mapping_test
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/cli)
  set_tests_properties(cli.background_mapping PROPERTIES TIMEOUT 600
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;DEEPTAM_CLI=$<TARGET_FILE:deeptam_cli>")
  add_test(NAME data.run_outputs_truncated_jpeg
           COMMAND ${DEEPTAM_PYTHON} -m unittest -v run_outputs_test.KitchenTruncatedJpeg
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/cli)
  add_test(NAME reliability.kill_run
           COMMAND ${DEEPTAM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/reliability/kill_test.py
                   --cli $<TARGET_FILE:deeptam_cli> --kills 8 --frames 24)
  set_tests_properties(cli.run_outputs data.run_outputs_truncated_jpeg reliability.kill_run
                       PROPERTIES TIMEOUT 900
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;DEEPTAM_CLI=$<TARGET_FILE:deeptam_cli>")
  set_tests_properties(cli.run_outputs cli.background_mapping PROPERTIES LABELS cli)
  set_tests_properties(data.run_outputs_truncated_jpeg PROPERTIES LABELS data
                       SKIP_REGULAR_EXPRESSION "skipped 'needs")
  set_tests_properties(reliability.kill_run PROPERTIES LABELS cli)
endif()
