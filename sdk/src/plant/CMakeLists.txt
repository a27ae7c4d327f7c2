target_sources(r2r PRIVATE relay_state.cpp hybrid_integrator.cpp fast_integrator.cpp cvode_integrator.cpp
                           current_sensor.cpp effects.cpp plant_theta.cpp flux_loop.cpp
                           simulated_relay.cpp relay_batch.cpp lane_step_sse2.cpp)
# The RK4 step and its lock-step copies must do the same IEEE operations: no contraction into FMA (which GCC does
# under -march with FMA), so that the lanes' bits are the scalar path's whatever the target. (Source properties are
# seen by the targets of their directory only: TARGET_DIRECTORY names r2r's, sdk/.)
set_source_files_properties(fast_integrator.cpp hybrid_integrator.cpp simulated_relay.cpp relay_batch.cpp
                            lane_step_sse2.cpp TARGET_DIRECTORY r2r PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# On x86-64 the lane step also comes in 4-double AVX2 vectors, in its own file compiled for AVX2 (and nothing else
# compiled so): RelayBatch calls it only where the CPU has AVX2 (docs/performance.md, "AVX2 at run time").
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(r2r PRIVATE lane_step_avx2.cpp)
  set_source_files_properties(lane_step_avx2.cpp TARGET_DIRECTORY r2r PROPERTIES
                              COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
  set_source_files_properties(relay_batch.cpp TARGET_DIRECTORY r2r PROPERTIES COMPILE_DEFINITIONS R2R_LANES_AVX2)
endif()
