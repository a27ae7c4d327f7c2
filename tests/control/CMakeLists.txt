r2r_add_test(control_test SOURCES smoothstep_test.cpp flat_controller_test.cpp closed_detector_test.cpp flatness_roundtrip_test.cpp
                           extended_model_test.cpp)
target_include_directories(control_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
