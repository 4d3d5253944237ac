# docs/errors.md is generated from the tests of this folder (gen_errors_md.py). This CTest fails
# when the committed file differs from what the tests produce; regenerate with
#   python3 tests/errors/gen_errors_md.py --bin-dir <build>/tests
find_program(DEEPTAM_ERRORS_PYTHON NAMES python3)
if(DEEPTAM_ERRORS_PYTHON AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME errors_catalogue_up_to_date
           COMMAND ${DEEPTAM_ERRORS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gen_errors_md.py
                   --bin-dir $<TARGET_FILE_DIR:dataset_errors_test>
                   --check ${PROJECT_SOURCE_DIR}/docs/errors.md)
  set_tests_properties(errors_catalogue_up_to_date PROPERTIES LABELS errors TIMEOUT 300)
endif()
