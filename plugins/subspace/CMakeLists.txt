# subspace: needs libr2r (FlatController::sensitivity gives the directions the cost can see) and Eigen.
r2r_add_strategy_plugin(subspace SOURCES subspace_strategy.cpp subspace_basis.cpp
                        LIBS r2r_plugin_common r2r::r2r Eigen3::Eigen)
