r2r_add_test(identify_test SOURCES reading_model_test.cpp sensor_lag_test.cpp)
target_include_directories(identify_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
