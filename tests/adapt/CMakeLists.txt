# The plugin SDK's header-only pieces (options reader, C++ adapter) and the host's problem description.
r2r_add_test(sdk_options_test SOURCES sdk_options_test.cpp LIBS yaml-cpp)
r2r_add_test(sdk_adapter_test SOURCES sdk_adapter_test.cpp)
r2r_add_test(strategy_problem_test SOURCES strategy_problem_test.cpp)
# One id rule for the loader, the config and the docs.
r2r_add_test(strategy_id_test SOURCES strategy_id_test.cpp)
target_compile_definitions(strategy_id_test PRIVATE R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
r2r_add_test(adequacy_test SOURCES adequacy_test.cpp)
r2r_add_test(consistency_test SOURCES consistency_test.cpp)
