# Install rules of libr2r (component "runtime") and of the SDK (component "sdk"): public headers, the r2r::sdk
# interface target, the CMake package (find_package(r2r) + r2r_add_strategy_plugin) and r2r.pc for pkg-config.
# The plugins install themselves (component "plugins"), the daemon and tools theirs ("daemon", "tools").
#   cmake --install build --prefix /opt/r2r                      # everything
#   cmake --install build --prefix /opt/r2r --component sdk      # what a plugin or tool author builds against
# Packaging (CPack, cmake/R2RPackage.cmake): r2r = runtime, daemon, tools, plugins; r2r-dev = sdk.
include_guard(GLOBAL)
include(CMakePackageConfigHelpers)

set(R2R_CMAKE_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/r2r")

install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/r2r" DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}" COMPONENT sdk)
set_target_properties(r2r_sdk PROPERTIES EXPORT_NAME sdk)
set_target_properties(r2r PROPERTIES EXPORT_NAME r2r)
# libr2r.so.0 (and its real name) is what the executables need; the libr2r.so link is for building against it.
install(TARGETS r2r r2r_sdk EXPORT r2rTargets
  LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT runtime NAMELINK_COMPONENT sdk
  ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT sdk
  RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT runtime
  INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(EXPORT r2rTargets NAMESPACE r2r:: DESTINATION "${R2R_CMAKE_INSTALL_DIR}" COMPONENT sdk)

configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/r2rConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/cmake/r2rConfig.cmake"
  INSTALL_DESTINATION "${R2R_CMAKE_INSTALL_DIR}"
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR CMAKE_INSTALL_LIBDIR R2R_PLUGIN_INSTALL_DIR)
# 0.x: a minor release may change the C++ API of libr2r (the plugin ABI has its own major).
write_basic_package_version_file("${PROJECT_BINARY_DIR}/cmake/r2rConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES
  "${PROJECT_BINARY_DIR}/cmake/r2rConfig.cmake"
  "${PROJECT_BINARY_DIR}/cmake/r2rConfigVersion.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/R2RStrategyPlugin.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/r2r_strategy_plugin.map"
  DESTINATION "${R2R_CMAKE_INSTALL_DIR}" COMPONENT sdk)

# r2r.pc names the prefix it is installed under, which is known at install time only (--prefix, cpack).
# So does its plugindir: R2R_LOCAL_PLUGIN_DIR under /usr (a package's own directory is the package manager's),
# ${pkgplugindir} under any other prefix (as r2rConfig.cmake decides R2R_PLUGIN_INSTALL_DIR).
set(R2R_INSTALL_PREFIX "@R2R_INSTALL_PREFIX@")  # kept for the install-time substitution
set(R2R_USER_PLUGIN_DIR "@R2R_USER_PLUGIN_DIR@")  # likewise
configure_file("${PROJECT_SOURCE_DIR}/cmake/r2r.pc.in" "${PROJECT_BINARY_DIR}/cmake/r2r.pc.in" @ONLY)
set(_r2r_pc_code [==[
  include("@PROJECT_SOURCE_DIR@/cmake/R2RInstallTime.cmake")
  r2r_install_full_dir(_r2r_pc_dir "@CMAKE_INSTALL_LIBDIR@/pkgconfig")
  if(NOT "@R2R_LOCAL_PLUGIN_DIR@" STREQUAL "" AND CMAKE_INSTALL_PREFIX STREQUAL "/usr")
    set(_r2r_user_plugin_dir "@R2R_LOCAL_PLUGIN_DIR@")
  else()
    set(_r2r_user_plugin_dir "\${pkgplugindir}")
  endif()
  r2r_install_rendered("@PROJECT_BINARY_DIR@/cmake/r2r.pc.in" "${_r2r_pc_dir}" r2r.pc
                       "@PROJECT_BINARY_DIR@/install-time" "@R2R_INSTALL_PREFIX@=>${CMAKE_INSTALL_PREFIX}"
                       "@R2R_USER_PLUGIN_DIR@=>${_r2r_user_plugin_dir}")
]==])
string(CONFIGURE "${_r2r_pc_code}" _r2r_pc_code @ONLY)
install(CODE "${_r2r_pc_code}" COMPONENT sdk)
