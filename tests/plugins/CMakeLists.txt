# Plugin tests: the conformance suite over every plugin built into build/lib/r2r/plugins, the loader's errors on
# fixture plugins, the shared Nelder–Mead core, the first-party strategies' own rules, the out-of-tree example.
add_subdirectory(fixtures)

get_property(_r2r_plugins GLOBAL PROPERTY R2R_STRATEGY_PLUGIN_TARGETS)
set(_r2r_real_plugins ${_r2r_plugins})
list(REMOVE_ITEM _r2r_real_plugins ${R2R_FIXTURE_TARGETS})

# gtest_discover_tests lists the parameterised cases by running the binary, which scans the plugin directory:
# the plugins must be built first.
r2r_add_test(plugin_conformance_test SOURCES conformance_test.cpp)
target_compile_definitions(plugin_conformance_test PRIVATE R2R_TEST_PLUGIN_DIR="${R2R_PLUGIN_OUTPUT_DIRECTORY}")
add_dependencies(plugin_conformance_test ${_r2r_real_plugins})
# Relinking reruns the discovery: do it whenever a plugin changes, so the list of cases follows the plugins.
foreach(_p IN LISTS _r2r_real_plugins)
  set_property(TARGET plugin_conformance_test APPEND PROPERTY LINK_DEPENDS $<TARGET_FILE:${_p}>)
endforeach()

r2r_add_test(plugin_loader_test SOURCES loader_test.cpp)
target_compile_definitions(plugin_loader_test PRIVATE R2R_TEST_FIXTURE_DIR="${R2R_FIXTURE_DIR}")
add_dependencies(plugin_loader_test ${_r2r_plugins})

r2r_add_test(online_nelder_mead_test SOURCES online_nelder_mead_test.cpp state_codec_test.cpp LIBS r2r_plugin_common)

r2r_add_test(first_party_strategies_test SOURCES first_party_strategies_test.cpp LIBS r2r_plugin_common)
target_compile_definitions(first_party_strategies_test PRIVATE R2R_TEST_PLUGIN_DIR="${R2R_PLUGIN_OUTPUT_DIRECTORY}")
add_dependencies(first_party_strategies_test ${_r2r_real_plugins})

# The out-of-tree example: install the SDK to a scratch prefix, build sdk/examples/strategy_example against it
# (scripts/build-example-plugin.sh), then load the result and run it. Slow: it configures and builds a project.
set(_r2r_example_work ${PROJECT_BINARY_DIR}/example-plugin)
add_test(NAME example_plugin_build
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/build-example-plugin.sh ${PROJECT_BINARY_DIR} ${_r2r_example_work})
set_tests_properties(example_plugin_build PROPERTIES LABELS "slow" FIXTURES_SETUP r2r_example_plugin TIMEOUT 600)
add_executable(example_plugin_test example_plugin_test.cpp)
target_link_libraries(example_plugin_test PRIVATE r2r::r2r r2r_warnings GTest::gtest_main)
set_target_properties(example_plugin_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
target_compile_definitions(example_plugin_test PRIVATE R2R_EXAMPLE_PLUGIN_DIR="${_r2r_example_work}/build/plugins")
add_test(NAME example_plugin_test COMMAND example_plugin_test)
set_tests_properties(example_plugin_test PROPERTIES LABELS "slow" FIXTURES_REQUIRED r2r_example_plugin)

r2r_add_test(recovery_test SOURCES recovery_test.cpp)
target_compile_definitions(recovery_test PRIVATE R2R_TEST_PLUGIN_DIR="${R2R_PLUGIN_OUTPUT_DIRECTORY}")
add_dependencies(recovery_test ${_r2r_real_plugins})

# The ceres strategy's fit, called directly (plugins/ceres: the tangent Jacobian, the kept start, the time limit).
if(TARGET r2r_ceres_fit)
  r2r_add_test(ceres_fit_test SOURCES ceres_fit_test.cpp LIBS r2r_ceres_fit)
endif()

# The ceres strategy's refit in closed loop on simulated devices (kept starts, the time limit, its options).
r2r_add_test(ceres_refit_test SOURCES ceres_refit_test.cpp)
target_compile_definitions(ceres_refit_test PRIVATE R2R_TEST_PLUGIN_DIR="${R2R_PLUGIN_OUTPUT_DIRECTORY}")
add_dependencies(ceres_refit_test r2r_strategy_ceres)
