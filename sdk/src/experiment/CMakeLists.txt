target_sources(r2r PRIVATE metrics.cpp operation_cycle.cpp operation_pipeline.cpp capture_resistance.cpp device_run.cpp
  # The Monte Carlo of case study §9: percentiles, settings, records, the runner, the summary, sensitivity.
  percentiles.cpp montecarlo_settings.cpp device_record.cpp device_simulation.cpp montecarlo_plan.cpp
  record_store.cpp record_source.cpp montecarlo_runner.cpp montecarlo_summary.cpp sensitivity.cpp
  # The robustness sweep of §11: a plan of cells, each an ordinary Monte Carlo.
  robustness_plan.cpp)
# The runner's thread pool.
target_link_libraries(r2r PRIVATE Threads::Threads)
