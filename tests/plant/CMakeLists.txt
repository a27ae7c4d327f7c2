r2r_add_test(plant_test SOURCES soft_landing_test.cpp integrator_agreement_test.cpp contact_test.cpp sensor_test.cpp
                         held_stages_test.cpp eddy_test.cpp gap_curvature_test.cpp drift_test.cpp
                         impact_sensor_test.cpp effects_agreement_test.cpp
                         eddy_sanity_test.cpp flux_loop_test.cpp relay_batch_test.cpp)
target_include_directories(plant_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
