# Optional OpenCV (docs/opencv.md). Debian splits OpenCV into per-module -dev packages and only
# the libopencv-dev metapackage ships OpenCVConfig.cmake, so the modules are found one by one
# (header + library): libopencv-core-dev alone is enough for the cv::Mat adapter (ports/opencv),
# libopencv-contrib-dev (rgbd, with imgproc) adds the tracking peer (bench/peers).
# Creates deeptam::opencv_<module> IMPORTED targets at the top level (visible everywhere) and
# sets DEEPTAM_HAVE_OPENCV_<MODULE>.
set(DEEPTAM_WITH_OPENCV AUTO CACHE STRING "OpenCV adapter and cv::rgbd peer: AUTO, ON or OFF")
set_property(CACHE DEEPTAM_WITH_OPENCV PROPERTY STRINGS AUTO ON OFF)

function(deeptam_find_opencv_module module header)
  string(TOUPPER ${module} upper)
  set(DEEPTAM_HAVE_OPENCV_${upper} OFF PARENT_SCOPE)
  if(DEEPTAM_WITH_OPENCV STREQUAL "OFF")
    return()
  endif()
  find_path(DEEPTAM_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
  find_path(DEEPTAM_OPENCV_${upper}_HEADER_DIR ${header} PATH_SUFFIXES opencv4)
  find_library(DEEPTAM_OPENCV_${upper}_LIBRARY opencv_${module})
  if(DEEPTAM_OPENCV_INCLUDE_DIR AND DEEPTAM_OPENCV_${upper}_HEADER_DIR AND DEEPTAM_OPENCV_${upper}_LIBRARY)
    if(NOT TARGET deeptam::opencv_${module})
      add_library(deeptam::opencv_${module} UNKNOWN IMPORTED)
      set_target_properties(deeptam::opencv_${module} PROPERTIES
        IMPORTED_LOCATION ${DEEPTAM_OPENCV_${upper}_LIBRARY}
        INTERFACE_INCLUDE_DIRECTORIES ${DEEPTAM_OPENCV_INCLUDE_DIR})
    endif()
    set(DEEPTAM_HAVE_OPENCV_${upper} ON PARENT_SCOPE)
  endif()
endfunction()

deeptam_find_opencv_module(core opencv2/core.hpp)
deeptam_find_opencv_module(imgproc opencv2/imgproc.hpp)
deeptam_find_opencv_module(rgbd opencv2/rgbd.hpp)
if(DEEPTAM_WITH_OPENCV STREQUAL "ON" AND NOT DEEPTAM_HAVE_OPENCV_CORE)
  message(FATAL_ERROR "deeptam: DEEPTAM_WITH_OPENCV=ON but OpenCV core (libopencv-core-dev) was not found")
endif()
if(NOT DEEPTAM_WITH_OPENCV STREQUAL "OFF")
  message(STATUS "deeptam: OpenCV adapter: ${DEEPTAM_HAVE_OPENCV_CORE}; cv::rgbd peer: "
                 "${DEEPTAM_HAVE_OPENCV_RGBD} (imgproc ${DEEPTAM_HAVE_OPENCV_IMGPROC})")
endif()
