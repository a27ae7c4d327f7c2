target_sources(r2r PRIVATE relay_state.cpp hybrid_integrator.cpp fast_integrator.cpp cvode_integrator.cpp
                           current_sensor.cpp effects.cpp plant_theta.cpp flux_loop.cpp
                           simulated_relay.cpp relay_batch.cpp)
# The RK4 step and its lock-step copy must do the same IEEE operations: no contraction into FMA (which GCC does
# under -march with FMA), so that the lanes' bits are the scalar path's whatever the target. (Source properties are
# seen by the targets of their directory only: TARGET_DIRECTORY names r2r's, sdk/.)
set_source_files_properties(fast_integrator.cpp hybrid_integrator.cpp simulated_relay.cpp relay_batch.cpp
                            TARGET_DIRECTORY r2r PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
