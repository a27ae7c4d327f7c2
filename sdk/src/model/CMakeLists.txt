target_sources(r2r PRIVATE rho.cpp theta.cpp device.cpp noise.cpp drift.cpp)
