# Install rules of the SDK (component "sdk"): public headers, libr2r, the r2r::sdk interface target and the CMake
# package (find_package(r2r) + r2r_add_strategy_plugin). The plugins install themselves (component "plugins").
#   cmake --install build --prefix /opt/r2r --component sdk
include_guard(GLOBAL)
include(CMakePackageConfigHelpers)

set(R2R_CMAKE_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/r2r")

install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/r2r" DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}" COMPONENT sdk)
set_target_properties(r2r_sdk PROPERTIES EXPORT_NAME sdk)
set_target_properties(r2r PROPERTIES EXPORT_NAME r2r)
install(TARGETS r2r r2r_sdk EXPORT r2rTargets
  LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT sdk
  ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT sdk
  RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT sdk
  INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(EXPORT r2rTargets NAMESPACE r2r:: DESTINATION "${R2R_CMAKE_INSTALL_DIR}" COMPONENT sdk)

configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/r2rConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/cmake/r2rConfig.cmake"
  INSTALL_DESTINATION "${R2R_CMAKE_INSTALL_DIR}"
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR R2R_PLUGIN_INSTALL_DIR)
# 0.x: a minor release may change the C++ API of libr2r (the plugin ABI has its own major).
write_basic_package_version_file("${PROJECT_BINARY_DIR}/cmake/r2rConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES
  "${PROJECT_BINARY_DIR}/cmake/r2rConfig.cmake"
  "${PROJECT_BINARY_DIR}/cmake/r2rConfigVersion.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/R2RStrategyPlugin.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/r2r_strategy_plugin.map"
  DESTINATION "${R2R_CMAKE_INSTALL_DIR}" COMPONENT sdk)
