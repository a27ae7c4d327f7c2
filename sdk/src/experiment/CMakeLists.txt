target_sources(r2r PRIVATE metrics.cpp)
