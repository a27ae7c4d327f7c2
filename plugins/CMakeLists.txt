# First-party strategy plugins, each built with r2r_add_strategy_plugin exactly as a third party would
# (docs/plugin-guide.md). common/ holds header-only pieces they share (not installed, not part of the SDK).
add_library(r2r_plugin_common INTERFACE)
target_include_directories(r2r_plugin_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/common)

add_subdirectory(nelder_mead)
add_subdirectory(r2r_dm)
add_subdirectory(nlopt)
add_subdirectory(ceres)
add_subdirectory(subspace)
