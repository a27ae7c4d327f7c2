# The Monte Carlo of case study §9: percentiles, settings, records, sensitivity, the device work unit (library),
# and r2r-sim montecarlo / merge / sensitivity run as real processes on small N.
r2r_add_test(montecarlo_library_test
  SOURCES percentiles_test.cpp montecarlo_settings_test.cpp record_store_test.cpp sensitivity_test.cpp
          montecarlo_summary_test.cpp capture_resistance_test.cpp
          device_simulation_test.cpp metrics_reference_test.cpp robustness_plan_test.cpp
          measurement_chain_test.cpp
  LIBS yaml-cpp)
target_compile_definitions(montecarlo_library_test PRIVATE
  R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  R2R_TEST_PLUGIN_DIR="${R2R_PLUGIN_OUTPUT_DIRECTORY}")
add_dependencies(montecarlo_library_test r2r_strategy_nelder_mead r2r_strategy_r2r_dm)

# Label "threads": r2r-sim montecarlo runs its units on a thread pool (the ThreadSanitizer job runs these).
r2r_add_test(montecarlo_cli_test SOURCES montecarlo_cli_test.cpp LIBS nlohmann_json::nlohmann_json LABELS threads)
target_compile_definitions(montecarlo_cli_test PRIVATE
  R2R_SIM_EXE="$<TARGET_FILE:r2r-sim>"
  R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(montecarlo_cli_test r2r-sim r2r_strategy_nelder_mead r2r_strategy_r2r_dm)
target_include_directories(montecarlo_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# The exit codes a batch system acts on, real signals, and scripts/r2r-sim-array.sbatch with a stand-in scontrol.
r2r_add_test(montecarlo_exit_test SOURCES montecarlo_exit_test.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(montecarlo_exit_test PRIVATE
  R2R_SIM_EXE="$<TARGET_FILE:r2r-sim>"
  R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  R2R_BINARY_DIR="${PROJECT_BINARY_DIR}")  # for daemon/daemon_test_support.hpp (its Process)
add_dependencies(montecarlo_exit_test r2r-sim r2r_strategy_nelder_mead r2r_strategy_r2r_dm)
target_include_directories(montecarlo_exit_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# The data: export (HDF5, CSV; read back with python3-h5py and pandas), --device-index, compare-montecarlo.sh.
r2r_add_test(montecarlo_data_test SOURCES montecarlo_data_test.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(montecarlo_data_test PRIVATE
  R2R_SIM_EXE="$<TARGET_FILE:r2r-sim>"
  R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(montecarlo_data_test r2r-sim r2r_strategy_nelder_mead r2r_strategy_r2r_dm)
target_include_directories(montecarlo_data_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# r2r-sim robustness (the sweep of §11) and its merge, as real processes on a small plan; label "threads" as
# montecarlo_cli_test (the cells run on the runner's thread pool).
r2r_add_test(robustness_cli_test SOURCES robustness_cli_test.cpp LIBS nlohmann_json::nlohmann_json LABELS threads)
target_compile_definitions(robustness_cli_test PRIVATE
  R2R_SIM_EXE="$<TARGET_FILE:r2r-sim>"
  R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(robustness_cli_test r2r-sim r2r_strategy_nelder_mead r2r_strategy_r2r_dm)
target_include_directories(robustness_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
