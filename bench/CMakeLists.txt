# Google Benchmark targets. Their results are recorded in docs/performance.md, never asserted in tests.
add_executable(r2r_bench operation_bench.cpp)
target_link_libraries(r2r_bench PRIVATE r2r::r2r r2r_warnings benchmark::benchmark benchmark::benchmark_main)

# The ceres strategy's refit in closed loop (docs/performance.md, "The ceres refit"): the plugin as built into the
# plugin directory, driven by the device runner of r2r-sim.
if(TARGET r2r_strategy_ceres)
  add_executable(r2r_ceres_bench ceres_refit_bench.cpp)
  target_link_libraries(r2r_ceres_bench PRIVATE r2r::r2r r2r_warnings benchmark::benchmark benchmark::benchmark_main)
  target_compile_definitions(r2r_ceres_bench PRIVATE R2R_BENCH_PLUGIN_DIR="${R2R_PLUGIN_OUTPUT_DIRECTORY}")
  add_dependencies(r2r_ceres_bench r2r_strategy_ceres)
endif()
if(TARGET r2r_ceres_fit)
  add_executable(r2r_ceres_model_bench ceres_model_bench.cpp)
  target_link_libraries(r2r_ceres_model_bench PRIVATE r2r_ceres_fit r2r_warnings benchmark::benchmark
                                                      benchmark::benchmark_main)
endif()

# What r2r identifies from the current alone against the simulated plant's truth, per cell of a robustness sweep
# (docs/results/identification.md): a measurement program, not a Google Benchmark.
add_executable(r2r_identification identification.cpp)
target_link_libraries(r2r_identification PRIVATE r2r::r2r r2r_warnings)
if(TARGET r2r_strategy_nelder_mead)
  add_dependencies(r2r_identification r2r_strategy_nelder_mead)
endif()
if(R2R_BUILD_TESTS)
  # The program's own behaviour on two devices: R̂ exact in class, the undescribed drop's +3–5 % R̂, one sample
  # of delay identified as a lag of 10 µs (0.95–1) by both devices; a plant the sweep has not is refused by name.
  add_test(NAME r2r_identification.table
           COMMAND r2r_identification --config ${PROJECT_SOURCE_DIR}/configs/robustness-chain.yaml --devices 2
                   --operations 12 --threads 1 --points baseline,drop-0.5,delay-1)
  set_tests_properties(r2r_identification.table PROPERTIES PASS_REGULAR_EXPRESSION
    "\\| baseline \\(2, 12\\) \\| 1 / 1 / 1 \\|.*\\| drop-0\\.5 \\(2, 12\\) \\| 1\\.0[2-5][0-9]* / 1\\.0[3-5].*\\| delay-1 \\(2\\) \\| 10 \\| 2 \\| [^|]* \\| 0\\.9[5-9]")
  add_test(NAME r2r_identification.unknown_point
           COMMAND r2r_identification --config ${PROJECT_SOURCE_DIR}/configs/robustness-chain.yaml --points nonsense)
  set_tests_properties(r2r_identification.unknown_point PROPERTIES PASS_REGULAR_EXPRESSION
    "--points: no plant 'nonsense' in .*robustness-chain\\.yaml; it has: baseline sensor_offset-0\\.002")
endif()

# The consistency verdict per plant (docs/results/robustness/consistency.md): an ordinary program, not a
# benchmark; it plays the test plants' own stages (tests/support/out_of_class_plants.hpp) too.
add_executable(r2r_consistency_cells consistency_cells.cpp)
target_link_libraries(r2r_consistency_cells PRIVATE r2r::r2r r2r_warnings)
target_include_directories(r2r_consistency_cells PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(r2r_consistency_cells PRIVATE R2R_BENCH_PLUGIN_DIR="${R2R_PLUGIN_OUTPUT_DIRECTORY}")
if(TARGET r2r_strategy_nelder_mead)
  add_dependencies(r2r_consistency_cells r2r_strategy_nelder_mead)
endif()
