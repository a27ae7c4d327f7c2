r2r_add_strategy_plugin(r2r_dm SOURCES r2r_dm.cpp LIBS r2r_plugin_common)
