# Host-side conversion library: .dtq writer, graph builders, calibration, quantization.
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(deeptam_quant STATIC ${srcs})
add_library(deeptam::quant ALIAS deeptam_quant)
target_include_directories(deeptam_quant PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include>)
target_link_libraries(deeptam_quant PUBLIC deeptam PRIVATE deeptam_io deeptam_json)
deeptam_set_warnings(deeptam_quant)

# Weight readers (tf_checkpoint.cc, npz_reader.cc, and weight_sources.cc on top of them): snappy
# for TF .index blocks, zlib for .npz. Required on the host (scripts/install-deps.sh installs
# them); a cross build, where the target's copies are usually absent, leaves the readers out
# (the converters run on the host).
find_package(ZLIB)
find_path(DEEPTAM_SNAPPY_INCLUDE_DIR snappy.h)
find_library(DEEPTAM_SNAPPY_LIBRARY snappy)
set(DEEPTAM_HAVE_WEIGHT_READERS ON CACHE INTERNAL "quant/ has the .npz and TF checkpoint readers")
if(ZLIB_FOUND AND DEEPTAM_SNAPPY_INCLUDE_DIR AND DEEPTAM_SNAPPY_LIBRARY)
  target_include_directories(deeptam_quant PRIVATE ${DEEPTAM_SNAPPY_INCLUDE_DIR})
  target_link_libraries(deeptam_quant PRIVATE ${DEEPTAM_SNAPPY_LIBRARY} ZLIB::ZLIB)
elseif(CMAKE_CROSSCOMPILING)
  message(STATUS "deeptam: zlib/snappy for the target not found; weight readers not built")
  set(DEEPTAM_HAVE_WEIGHT_READERS OFF CACHE INTERNAL "")
  foreach(f tf_checkpoint.cc npz_reader.cc weight_sources.cc)
    get_target_property(s deeptam_quant SOURCES)
    list(REMOVE_ITEM s ${CMAKE_CURRENT_SOURCE_DIR}/${f})
    set_target_properties(deeptam_quant PROPERTIES SOURCES "${s}")
  endforeach()
else()
  message(FATAL_ERROR "deeptam: zlib and snappy are required by the weight readers "
                      "(quant/tf_checkpoint.cc, quant/npz_reader.cc). Install zlib1g-dev libsnappy-dev.")
endif()
