# tools/r2r-sim: the built binary is run in temporary directories (a real process, real files, real exit codes).
r2r_add_test(r2r_sim_test SOURCES r2r_sim_test.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(r2r_sim_test PRIVATE
  R2R_SIM_EXE="$<TARGET_FILE:r2r-sim>"
  R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(r2r_sim_test r2r-sim)
target_include_directories(r2r_sim_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# run --strategy a,b: several strategies on one device.
r2r_add_test(run_strategies_test SOURCES run_strategies_test.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(run_strategies_test PRIVATE
  R2R_SIM_EXE="$<TARGET_FILE:r2r-sim>"
  R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(run_strategies_test r2r-sim r2r_strategy_nelder_mead r2r_strategy_r2r_dm)
target_include_directories(run_strategies_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
