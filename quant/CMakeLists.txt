# Host-side conversion library: .dtq writer, graph builders, calibration, quantization.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(deeptam_quant STATIC ${srcs})
add_library(deeptam::quant ALIAS deeptam_quant)
target_include_directories(deeptam_quant PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include>)
target_link_libraries(deeptam_quant PUBLIC deeptam)
deeptam_set_warnings(deeptam_quant)
