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
