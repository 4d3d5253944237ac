# CTest driver (cmake -P): install the build tree's package into a temporary prefix, then
# configure, build and run tests/package/consumer against it with find_package(deeptam).
#   -DBUILD_DIR= -DSOURCE_DIR= -DWORK_DIR= -DWRITE_MODEL= -DGENERATOR= -DCXX=
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix --component devel)
foreach(f include/deeptam/engine.h lib/libdeeptam.a lib/cmake/deeptam/deeptamConfig.cmake
          lib/cmake/deeptam/deeptamConfigVersion.cmake lib/cmake/deeptam/deeptamTargets.cmake)
  if(NOT EXISTS ${WORK_DIR}/prefix/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
run(${WRITE_MODEL} ${WORK_DIR}/tiny.dtq)
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/package/consumer -B ${WORK_DIR}/build -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix)
message(STATUS "${last_output}")
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run(${WORK_DIR}/build/consumer ${WORK_DIR}/tiny.dtq)
message(STATUS "${last_output}")
if(NOT last_output MATCHES "required_arena_bytes [1-9][0-9]*")
  message(FATAL_ERROR "unexpected consumer output: ${last_output}")
endif()
