# r2r-sim: the simulation command line. One source file per subcommand (cmd_*.cpp) registering itself on the
# CLI11 app through commands.cpp; the rest are helpers shared by the subcommands.
add_executable(r2r-sim
  main.cpp
  commands.cpp
  cmd_operate.cpp
  cmd_uncontrolled.cpp
  cli_values.cpp
  sim_setup.cpp
  staged_output.cpp
  csv_writer.cpp
  summary_json.cpp
  gnuplot.cpp
  operation_output.cpp
  cmd_run.cpp
  run_output.cpp
  run_progress.cpp
  run_timing.cpp
  # The Monte Carlo (case study §9): montecarlo, merge, sensitivity and what they share.
  cmd_montecarlo.cpp
  cmd_merge.cpp
  cmd_sensitivity.cpp
  montecarlo_job.cpp
  montecarlo_output.cpp
  montecarlo_report.cpp
  montecarlo_selection.cpp
  progress_meter.cpp
  interrupt.cpp
  # export: the records as HDF5 or CSV.
  cmd_export.cpp
  run_records.cpp
  export_data.cpp
  export_hdf5.cpp
  export_csv.cpp
  # The robustness sweep of case study §11: a plan of Monte Carlo cells.
  cmd_robustness.cpp
  robustness_job.cpp
  robustness_output.cpp
  robustness_report.cpp
  robustness_merge.cpp)
# HDF5's C API from Debian's libhdf5-dev, the serial build (its pkg-config name, whatever MPI builds are installed).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5-serial)
# Its high-level library for the dimension scales (H5DS), which the pkg-config file does not name.
find_library(R2R_HDF5_HL NAMES hdf5_serial_hl hdf5_hl HINTS ${HDF5_LIBRARY_DIRS} REQUIRED)
target_link_libraries(r2r-sim PRIVATE r2r::r2r r2r_warnings CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::HDF5
  ${R2R_HDF5_HL})
target_compile_definitions(r2r-sim PRIVATE
  R2R_VERSION_STRING="${PROJECT_VERSION}"
  # Build-tree fallback for the gnuplot scripts; an installed binary finds them in ../share/r2r/plot.
  R2R_PLOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}/tools/plot"
  R2R_PLOT_INSTALL_RELDIR="${CMAKE_INSTALL_DATADIR}/r2r/plot")
install(TARGETS r2r-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
