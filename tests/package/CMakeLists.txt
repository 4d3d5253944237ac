# Package test: `cmake --install` into a temporary prefix, then an out-of-tree project built
# against it with find_package(deeptam) (label package; about 20 s).
if(CMAKE_CROSSCOMPILING OR DEEPTAM_SANITIZE)
  return()  # the consumer is built for the host with the host compiler
endif()
add_executable(deeptam_package_write_model ${CMAKE_CURRENT_SOURCE_DIR}/write_model.cc)
target_link_libraries(deeptam_package_write_model PRIVATE deeptam_quant)
add_test(NAME package_find_package
         COMMAND ${CMAKE_COMMAND}
                 -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_test
                 -DWRITE_MODEL=$<TARGET_FILE:deeptam_package_write_model>
                 -DGENERATOR=${CMAKE_GENERATOR}
                 -DCXX=${CMAKE_CXX_COMPILER}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/package_test.cmake)
set_tests_properties(package_find_package PROPERTIES LABELS "package;tools" TIMEOUT 120)
