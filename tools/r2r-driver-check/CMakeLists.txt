# r2r-driver-check: the conformance checker of relay drivers (stands in for r2rd on a driver socket).
add_executable(r2r-driver-check main.cpp checker.cpp)
target_link_libraries(r2r-driver-check PRIVATE r2rd_protocol r2r_warnings CLI11::CLI11)
target_compile_definitions(r2r-driver-check PRIVATE R2R_VERSION_STRING="${PROJECT_VERSION}")
install(TARGETS r2r-driver-check RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT sdk)
