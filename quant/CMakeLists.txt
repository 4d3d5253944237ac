# Host-side conversion library: .dtq writer, graph builders, calibration, quantization.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(deeptam_quant STATIC ${srcs})
add_library(deeptam::quant ALIAS deeptam_quant)
target_include_directories(deeptam_quant PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include>)
target_link_libraries(deeptam_quant PUBLIC deeptam)
deeptam_set_warnings(deeptam_quant)

# Weight readers (tf_checkpoint.cc, npz_reader.cc): snappy for TF .index blocks, zlib for .npz.
find_package(ZLIB REQUIRED)
find_path(DEEPTAM_SNAPPY_INCLUDE_DIR snappy.h)
find_library(DEEPTAM_SNAPPY_LIBRARY snappy)
if(NOT DEEPTAM_SNAPPY_INCLUDE_DIR OR NOT DEEPTAM_SNAPPY_LIBRARY)
  message(FATAL_ERROR "deeptam: snappy not found; it is required by the TensorFlow checkpoint "
                      "reader (quant/tf_checkpoint.cc). Install libsnappy-dev.")
endif()
target_include_directories(deeptam_quant PRIVATE ${DEEPTAM_SNAPPY_INCLUDE_DIR})
target_link_libraries(deeptam_quant PRIVATE ${DEEPTAM_SNAPPY_LIBRARY} ZLIB::ZLIB)
