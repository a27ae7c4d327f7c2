# Command-line tools: r2r-sim (one simulated operation, later the experiment) and its gnuplot scripts.
add_subdirectory(r2r-sim)

# The gnuplot scripts are data of the tools: installed next to them, found in the source tree when run from the
# build tree (see tools/r2r-sim/gnuplot.cpp for the lookup order).
install(DIRECTORY plot/ DESTINATION ${CMAKE_INSTALL_DATADIR}/r2r/plot COMPONENT tools FILES_MATCHING PATTERN "*.gp")
add_subdirectory(r2r-driver-check)
