target_sources(r2r PRIVATE smoothstep.cpp timeline.cpp flat_inversion.cpp flat_controller.cpp closed_detector.cpp)
# The profile's vector evaluation must do FlatInversion::at's IEEE operations: no contraction into FMA (which GCC
# does under -march with FMA), so that both give the same bits whatever the target.
set_source_files_properties(flat_inversion.cpp flat_controller.cpp TARGET_DIRECTORY r2r PROPERTIES
                            COMPILE_OPTIONS -ffp-contract=off)
