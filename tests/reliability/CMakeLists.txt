# reliability_driver: the program of scripts/soak.sh and scripts/determinism.sh (not a ctest;
# docs/reliability.md). Built in every tree with tests, cross builds included (its `run` mode
# needs only lib and quant); `prepare` and `soak` need the synthetic renderer.
add_executable(reliability_driver reliability_driver.cc)
target_link_libraries(reliability_driver PRIVATE deeptam_test_support)
if(TARGET deeptam_synthetic)
  target_link_libraries(reliability_driver PRIVATE deeptam_synthetic)
  target_compile_definitions(reliability_driver PRIVATE DEEPTAM_RELIABILITY_HAVE_RENDERER=1)
endif()
deeptam_set_warnings(reliability_driver)
