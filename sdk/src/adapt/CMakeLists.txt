# adapt: the strategy plugin host (loader, directories, problem, instance). The strategies are plugins (plugins/).
target_sources(r2r PRIVATE plugin_error.cpp plugin_loader.cpp plugin_dirs.cpp strategy_problem.cpp
                           strategy_instance.cpp adequacy.cpp consistency.cpp)
target_link_libraries(r2r PRIVATE ${CMAKE_DL_LIBS})

# The installed tree's plugin directory relative to the installed executables, so that an installed tool finds
# the installed plugins (R2R_PLUGIN_INSTALL_DIR comes from cmake/R2RStrategyPlugin.cmake).
file(RELATIVE_PATH _r2r_plugin_reldir "/prefix/${CMAKE_INSTALL_BINDIR}" "/prefix/${R2R_PLUGIN_INSTALL_DIR}")
# The administrator's directory (R2R_LOCAL_PLUGIN_DIR, top-level CMakeLists.txt), searched before it.
# TARGET_DIRECTORY: a source property is seen by the targets of the directory that sets it, and r2r is sdk/'s.
set_property(SOURCE plugin_dirs.cpp TARGET_DIRECTORY r2r APPEND PROPERTY COMPILE_DEFINITIONS
             "R2R_PLUGIN_INSTALL_RELDIR=\"${_r2r_plugin_reldir}\"" "R2R_LOCAL_PLUGIN_DIR=\"${R2R_LOCAL_PLUGIN_DIR}\"")
