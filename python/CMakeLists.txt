# Python module deeptam_py (pybind11 from Debian), built into <build>/python.
# CMake's FindPython first (pybind11's legacy FindPythonLibsNew fails hard on some setups).
# Debian's interpreter by default: it is the one with python3-torch for train.
# Not in cross builds: the module is for the host's Python (training, tests).
if(CMAKE_CROSSCOMPILING)
  return()
endif()
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG QUIET)
endif()
if(NOT (Python_FOUND AND pybind11_FOUND AND TARGET deeptam_synthetic))
  message(STATUS "deeptam: pybind11, Python or the renderer missing; deeptam_py is not built")
  return()
endif()
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
pybind11_add_module(deeptam_py MODULE ${srcs})
target_include_directories(deeptam_py PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(deeptam_py PRIVATE deeptam_synthetic deeptam_quant deeptam)
set_target_properties(deeptam_py PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
set(DEEPTAM_PY_PYTHON ${Python_EXECUTABLE} CACHE INTERNAL "Python that deeptam_py was built for")
if(DEEPTAM_BUILD_TESTS)
  add_test(NAME capture.python_module_matches_cli
           COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/capture/python_module_test.py
                   $<TARGET_FILE:deeptam_cli> $<TARGET_FILE_DIR:deeptam_py>
                   ${PROJECT_BINARY_DIR}/capture_python_module_test_out)
  set_tests_properties(capture.python_module_matches_cli PROPERTIES LABELS capture TIMEOUT 300)
  add_test(NAME geometry.python_bindings
           COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/geometry/python_geometry_test.py
                   $<TARGET_FILE_DIR:deeptam_py> ${PROJECT_SOURCE_DIR}/../shared/deeptam/fixtures)
  set_tests_properties(geometry.python_bindings PROPERTIES LABELS geometry TIMEOUT 300)
  add_test(NAME mapping.python_bindings
           COMMAND ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/mapping/python_mapping_test.py
                   $<TARGET_FILE_DIR:deeptam_py>)
  set_tests_properties(mapping.python_bindings PROPERTIES LABELS mapping TIMEOUT 300)
  if(DEEPTAM_SANITIZE MATCHES "address")
    # An ASan-built module in an uninstrumented interpreter: the runtime must come first in the
    # library list, and libstdc++ with it (else ASan's __cxa_throw interceptor has nothing to
    # forward to: a pybind11 exception aborts). CPython never frees its globals: no leak check.
    set(asan_rt_name libasan.so)
    if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      set(asan_rt_name libclang_rt.asan-${CMAKE_SYSTEM_PROCESSOR}.so)
    endif()
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=${asan_rt_name}
                    OUTPUT_VARIABLE asan_rt OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so
                    OUTPUT_VARIABLE stdcxx_rt OUTPUT_STRIP_TRAILING_WHITESPACE)
    set_tests_properties(capture.python_module_matches_cli geometry.python_bindings
                         mapping.python_bindings PROPERTIES
                         ENVIRONMENT "LD_PRELOAD=${asan_rt} ${stdcxx_rt};ASAN_OPTIONS=detect_leaks=0")
  endif()
endif()
