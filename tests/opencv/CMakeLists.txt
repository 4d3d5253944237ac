# The cv::Mat adapter (ports/opencv); registered under the capture label. Built only when
# OpenCV core is found (tests/CMakeLists.txt).
add_executable(opencv_adapter_test ${CMAKE_CURRENT_SOURCE_DIR}/opencv_adapter_test.cc)
target_link_libraries(opencv_adapter_test PRIVATE deeptam_test_support GTest::gtest_main deeptam_opencv)
if(TARGET deeptam_dataset)  # the real-frame round trip reads shared/data through it
  target_link_libraries(opencv_adapter_test PRIVATE deeptam_dataset)
  target_compile_definitions(opencv_adapter_test PRIVATE DEEPTAM_HAVE_DATASET=1)
endif()
target_compile_definitions(opencv_adapter_test PRIVATE
  DEEPTAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DEEPTAM_DATA_DIR_DEFAULT="${DEEPTAM_DATA_DIR_DEFAULT}")
gtest_discover_tests(opencv_adapter_test PROPERTIES LABELS capture DISCOVERY_TIMEOUT 120)
