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

  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(deeptam_render_bench ${CMAKE_CURRENT_SOURCE_DIR}/bench/render_bench.cc)
    target_link_libraries(deeptam_render_bench PRIVATE deeptam_capture_synthetic benchmark::benchmark)
    set_target_properties(deeptam_render_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
    deeptam_set_warnings(deeptam_render_bench)
  endif()

  # Python module (pybind11 from Debian): the renderer in memory for the training scripts.
  # CMake's FindPython first (pybind11's legacy FindPythonLibsNew fails hard on some setups).
  find_package(Python COMPONENTS Interpreter Development.Module QUIET)
  if(Python_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    pybind11_add_module(deeptam_synthetic MODULE ${CMAKE_CURRENT_SOURCE_DIR}/python/deeptam_synthetic.cc)
    target_link_libraries(deeptam_synthetic PRIVATE deeptam_capture_synthetic)
    set_target_properties(deeptam_synthetic PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
    if(DEEPTAM_BUILD_TESTS AND DEEPTAM_BUILD_TOOLS)
      set(DEEPTAM_CAPTURE_PYTHON ${Python_EXECUTABLE} CACHE INTERNAL "Python for the capture module test")
      function(deeptam_capture_python_test)
        add_test(NAME capture.python_module_matches_cli
                 COMMAND ${DEEPTAM_CAPTURE_PYTHON} ${PROJECT_SOURCE_DIR}/tests/capture/python_module_test.py
                         $<TARGET_FILE:deeptam_cli> $<TARGET_FILE_DIR:deeptam_synthetic>
                         ${PROJECT_BINARY_DIR}/capture_python_module_test_out)
        set_tests_properties(capture.python_module_matches_cli PROPERTIES LABELS capture TIMEOUT 300)
      endfunction()
      cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL deeptam_capture_python_test)
    endif()
  else()
    message(STATUS "deeptam: pybind11 not found; the deeptam_synthetic Python module is not built")
  endif()
else()
  message(STATUS "deeptam: libpng or libjpeg not found; the synthetic renderer is not built")
endif()
