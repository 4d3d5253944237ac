# ports/opencv: zero-copy cv::Mat views as deeptam image / depth inputs (needs OpenCV core only).
add_library(deeptam_opencv STATIC ${CMAKE_CURRENT_SOURCE_DIR}/opencv_adapter.cc)
add_library(deeptam::opencv ALIAS deeptam_opencv)
target_include_directories(deeptam_opencv PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(deeptam_opencv PUBLIC deeptam deeptam::opencv_core)
deeptam_embedded_flags(deeptam_opencv)  # no exceptions: only Mat header fields are read
