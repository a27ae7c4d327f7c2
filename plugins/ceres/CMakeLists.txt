# ceres: needs Ceres Solver (Debian libceres-dev) and libr2r (the simulated relay is the model it fits), found
# as a third-party plugin would find them.
find_package(Ceres 2.1 REQUIRED)
# The fit itself (the model's current, its Jacobian, the solve) as a static library: the plugin links it, and so
# do its plugin-level tests and the refit benchmark, which call it directly.
add_library(r2r_ceres_fit STATIC current_fit.cpp model_jacobian.cpp twin_proposal.cpp)
target_link_libraries(r2r_ceres_fit PUBLIC r2r_plugin_common r2r::r2r Ceres::ceres PRIVATE r2r_warnings)
target_include_directories(r2r_ceres_fit INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(r2r_ceres_fit PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden
                                               VISIBILITY_INLINES_HIDDEN ON)
r2r_add_strategy_plugin(ceres SOURCES ceres_strategy.cpp LIBS r2r_ceres_fit)
