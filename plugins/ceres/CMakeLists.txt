# ceres: needs Ceres Solver (Debian libceres-dev) and libr2r (the simulated relay is the model it fits), found
# as a third-party plugin would find them.
find_package(Ceres 2.1 REQUIRED)
r2r_add_strategy_plugin(ceres SOURCES ceres_strategy.cpp current_fit.cpp twin_proposal.cpp
                        LIBS r2r_plugin_common r2r::r2r Ceres::ceres)
