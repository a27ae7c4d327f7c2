# The plugin SDK's header-only pieces (options reader, C++ adapter) and the host's problem description.
r2r_add_test(sdk_options_test SOURCES sdk_options_test.cpp LIBS yaml-cpp)
r2r_add_test(sdk_adapter_test SOURCES sdk_adapter_test.cpp)
r2r_add_test(strategy_problem_test SOURCES strategy_problem_test.cpp)
