# nlopt: needs NLopt (Debian libnlopt-dev), found here as a third-party plugin would find it.
find_package(NLopt 2.7 REQUIRED)
find_package(Threads REQUIRED)
r2r_add_strategy_plugin(nlopt SOURCES nlopt_strategy.cpp nlopt_worker.cpp
                        LIBS r2r_plugin_common NLopt::nlopt Threads::Threads)
