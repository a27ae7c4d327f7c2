target_sources(r2r PRIVATE relay_state.cpp hybrid_integrator.cpp fast_integrator.cpp cvode_integrator.cpp
                           current_sensor.cpp effects.cpp plant_theta.cpp flux_loop.cpp
                           simulated_relay.cpp)
