# Strategies on the simulated devices (the acceptance numbers of issue 3) and the `r2r-sim run` command. The
# device loops run in process on the plugins built into build/lib/r2r/plugins; the command is run as a process.
get_property(_r2r_strategy_plugins GLOBAL PROPERTY R2R_STRATEGY_PLUGIN_TARGETS)
set(_r2r_first_party r2r_strategy_nelder_mead r2r_strategy_r2r_dm r2r_strategy_nlopt r2r_strategy_ceres
                     r2r_strategy_subspace)

r2r_add_test(strategies_test
  SOURCES r2r_im_test.cpp ceres_test.cpp subspace_test.cpp restore_in_loop_test.cpp impact_sensor_loop_test.cpp
          adequacy_run_test.cpp consistency_run_test.cpp)
target_compile_definitions(strategies_test PRIVATE R2R_TEST_PLUGIN_DIR="${R2R_PLUGIN_OUTPUT_DIRECTORY}")
target_include_directories(strategies_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # support/out_of_class_plants.hpp
add_dependencies(strategies_test ${_r2r_first_party})

if(TARGET r2r-sim)
  r2r_add_test(run_command_test SOURCES run_command_test.cpp LIBS nlohmann_json::nlohmann_json)
  target_compile_definitions(run_command_test PRIVATE
    R2R_SIM_EXE="$<TARGET_FILE:r2r-sim>" R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(run_command_test r2r-sim ${_r2r_first_party})
  target_include_directories(run_command_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)

  # The out-of-tree example plugin in the runner: the ctest fixture example_plugin_build (tests/plugins) builds it
  # into build/example-plugin; slow, like the fixture.
  add_executable(run_example_plugin_test run_example_plugin_test.cpp)
  target_link_libraries(run_example_plugin_test PRIVATE r2r_warnings GTest::gtest_main)
  set_target_properties(run_example_plugin_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_compile_definitions(run_example_plugin_test PRIVATE
    R2R_SIM_EXE="$<TARGET_FILE:r2r-sim>" R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    R2R_EXAMPLE_PLUGIN_DIR="${PROJECT_BINARY_DIR}/example-plugin/build/plugins")
  add_dependencies(run_example_plugin_test r2r-sim)
  target_include_directories(run_example_plugin_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  add_test(NAME run_example_plugin_test COMMAND run_example_plugin_test)
  set_tests_properties(run_example_plugin_test PROPERTIES LABELS "slow" FIXTURES_REQUIRED r2r_example_plugin)
endif()
