r2r_add_test(model_test SOURCES theta_test.cpp device_test.cpp noise_test.cpp)
