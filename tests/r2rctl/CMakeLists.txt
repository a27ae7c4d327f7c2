# tests/r2rctl: r2rctl as an operator uses it, against real r2rd processes (the helpers of tests/daemon): global
# flags in any place, words instead of raw JSON, one history limit, instances by name, and the same columns as
# r2rd --foreground.
r2r_add_test(r2rctl_test SOURCES r2rctl_test.cpp fleet_test.cpp LIBS nlohmann_json::nlohmann_json LABELS r2rctl)
target_include_directories(r2rctl_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon)
target_compile_definitions(r2rctl_test PRIVATE R2R_BINARY_DIR="${PROJECT_BINARY_DIR}" R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(r2rctl_test r2rd r2rctl r2r_strategy_nelder_mead r2r_strategy_r2r_dm)
