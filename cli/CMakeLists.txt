# The `deeptam` command: one program, one source file per subcommand (cmd_<name>.cc; `run` has
# one per mode, run_<mode>.cc). Its JSON is written with nlohmann-json (host/io/json_out.h; lib/
# stays free of it).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(deeptam_cli ${srcs})
set_target_properties(deeptam_cli PROPERTIES OUTPUT_NAME deeptam RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_compile_definitions(deeptam_cli PRIVATE DEEPTAM_VERSION_STRING="${PROJECT_VERSION}"
                           DEEPTAM_MODELS_DIR_DEFAULT="${PROJECT_SOURCE_DIR}/models")
target_link_libraries(deeptam_cli PRIVATE deeptam deeptam_quant CLI11::CLI11
                      nlohmann_json::nlohmann_json deeptam_json)
if(TARGET deeptam_synthetic)
  target_link_libraries(deeptam_cli PRIVATE deeptam_synthetic)
  target_link_libraries(deeptam_cli PRIVATE deeptam_eval)
endif()
# Live cameras for `deeptam run --camera` (cli/camera_source.cc).
if(TARGET deeptam_capture_v4l2)
  target_link_libraries(deeptam_cli PRIVATE deeptam_capture_v4l2)
  target_compile_definitions(deeptam_cli PRIVATE DEEPTAM_HAVE_V4L2=1)
endif()
if(TARGET deeptam_capture_libcamera)
  target_link_libraries(deeptam_cli PRIVATE deeptam_capture_libcamera)
  target_compile_definitions(deeptam_cli PRIVATE DEEPTAM_HAVE_LIBCAMERA=1)
endif()
deeptam_set_warnings(deeptam_cli)
# The command is glue around lib/ and host/ (which keep their -O3): at -O1 its files, each a
# large instantiation of CLI11 and nlohmann-json, compile in about two thirds of the time (a
# third of a host build is this folder), and nothing it prints changes (IEEE float at every
# level, -ffp-contract=off).
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  target_compile_options(deeptam_cli PRIVATE -O1)
endif()
install(TARGETS deeptam_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
