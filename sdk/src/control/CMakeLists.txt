target_sources(r2r PRIVATE smoothstep.cpp timeline.cpp flat_inversion.cpp flat_controller.cpp closed_detector.cpp
                           measurement_chain.cpp
                           inversion_phase_sse2.cpp)
# The profile's vector evaluation must do FlatInversion::at's IEEE operations: no contraction into FMA (which GCC
# does under -march with FMA), so that both give the same bits whatever the target.
set_source_files_properties(flat_inversion.cpp flat_controller.cpp inversion_phase_sse2.cpp TARGET_DIRECTORY r2r
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# On x86-64 the phase evaluation also comes in 4-double AVX2 vectors, in its own file compiled for AVX2, called
# only where the CPU has AVX2 (as the plant's lane step: docs/performance.md, "AVX2 at run time").
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(r2r PRIVATE inversion_phase_avx2.cpp)
  set_source_files_properties(inversion_phase_avx2.cpp TARGET_DIRECTORY r2r PROPERTIES
                              COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
  set_source_files_properties(flat_controller.cpp TARGET_DIRECTORY r2r PROPERTIES
                              COMPILE_DEFINITIONS R2R_INVERSION_AVX2)
endif()
