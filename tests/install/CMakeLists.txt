# tests/install: r2r as it is installed and deployed. The installed tree (scripts/install-test.sh on the prefix
# that the example_plugin_build fixture of tests/plugins installs: RUNPATH, pkg-config, the out-of-tree plugin
# deployed by `cmake --install`, the units' paths) and the template unit r2rd@.service beside r2rd.service.
add_test(NAME install_test
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/install-test.sh ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/example-plugin)
set_tests_properties(install_test PROPERTIES LABELS "slow" FIXTURES_REQUIRED r2r_example_plugin TIMEOUT 300)

r2r_add_test(units_test SOURCES units_test.cpp LIBS nlohmann_json::nlohmann_json LABELS daemon)
target_include_directories(units_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon)
target_compile_definitions(units_test PRIVATE R2R_BINARY_DIR="${PROJECT_BINARY_DIR}" R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(units_test r2rd r2rctl r2r_strategy_nelder_mead)
