target_sources(r2r PRIVATE smoothstep.cpp timeline.cpp flat_inversion.cpp flat_controller.cpp closed_detector.cpp)
