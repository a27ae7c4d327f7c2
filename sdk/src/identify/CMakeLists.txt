# Identification at a stop: what a capture shows where the armature cannot have moved (the reading model).
target_sources(r2r PRIVATE reading_model.cpp sensor_lag.cpp sensor_offset.cpp)
