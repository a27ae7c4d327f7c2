r2r_add_test(config_test SOURCES config_test.cpp yaml_reader_test.cpp validate_test.cpp effects_config_test.cpp
             actuation_config_test.cpp
             LIBS yaml-cpp)
# The tests read configs/*.yaml and docs/config.md from the source tree.
get_filename_component(_r2r_source_dir "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)
target_compile_definitions(config_test PRIVATE R2R_SOURCE_DIR="${_r2r_source_dir}")
