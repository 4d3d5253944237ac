# bench/peers: classical peers of the DeepTAM pipeline (docs/opencv.md). Built when OpenCV
# contrib's rgbd module (libopencv-contrib-dev) and imgproc are found (DEEPTAM_WITH_OPENCV AUTO).
add_executable(deeptam_opencv_odometry_peer ${CMAKE_CURRENT_SOURCE_DIR}/opencv_odometry_peer.cc)
set_target_properties(deeptam_opencv_odometry_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_include_directories(deeptam_opencv_odometry_peer PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(deeptam_opencv_odometry_peer PRIVATE deeptam_dataset
                      deeptam::opencv_rgbd deeptam::opencv_imgproc deeptam::opencv_core)
deeptam_set_warnings(deeptam_opencv_odometry_peer)
