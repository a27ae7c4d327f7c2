# r2rd (the controller daemon), r2rctl (its command-line client) and r2r-fake-driver (a relay driver process
# built on the simulator: the test partner of the driver protocol and the reference for driver writers).
find_package(spdlog REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# The metrics endpoint (daemon.metrics.listen): Debian's libmicrohttpd-dev.
pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd)

# The driver protocol (docs/driver-protocol.md): framing, CRC, message codecs. Shared by r2rd, the fake driver
# and the tests; no threads, no logging, no allocation after the buffers are sized.
add_library(r2rd_protocol STATIC src/crc32.cpp src/driver_protocol.cpp src/frame_io.cpp src/printable.cpp)
target_include_directories(r2rd_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(r2rd_protocol PUBLIC r2r::r2r PRIVATE r2r_warnings ZLIB::ZLIB)

# One operation record as a table row: r2rd --foreground and r2rctl watch/history print the same columns; and
# the sanitiser of outside text that both apply before printing or logging it.
add_library(r2r_record_table STATIC r2rctl/record_table.cpp r2rctl/safe_text.cpp)
target_include_directories(r2r_record_table PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/r2rctl)
target_link_libraries(r2r_record_table PUBLIC nlohmann_json::nlohmann_json PRIVATE r2r_warnings)

# Everything of r2rd but main(), so that tests can drive pieces of it in-process.
add_library(r2rd_core STATIC
  src/daemon_options.cpp
  src/logging.cpp
  src/metrics.cpp
  src/config_diff.cpp
  src/strategy_factory.cpp
  src/unix_socket.cpp
  src/state_store.cpp
  src/history_store.cpp
  src/operation_record.cpp
  src/adaptation_worker.cpp
  src/worker_turn.cpp
  src/worker_plans.cpp
  src/strategy_runner.cpp
  src/executor.cpp
  src/sim_executor.cpp
  src/driver_executor.cpp
  src/driver_chain.cpp
  src/control_server.cpp
  src/control_methods.cpp
  src/supervisor.cpp
  src/realtime.cpp
  src/allocation_audit.cpp
  src/daemon.cpp)
target_link_libraries(r2rd_core
  PUBLIC r2rd_protocol r2r::r2r nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads
  PRIVATE r2r_warnings PkgConfig::SYSTEMD PkgConfig::MICROHTTPD r2r_record_table)
target_compile_definitions(r2rd_core PUBLIC R2R_VERSION_STRING="${PROJECT_VERSION}")

add_executable(r2rd src/r2rd_main.cpp)
target_link_libraries(r2rd PRIVATE r2rd_core r2r_warnings CLI11::CLI11)

# r2rctl but main(): the client, the checks of r2rd's replies and the tables (the tests and the fuzz target of
# the reply checks link it).
add_library(r2rctl_core STATIC r2rctl/control_client.cpp r2rctl/tables.cpp r2rctl/instances.cpp
  r2rctl/reply_check.cpp)
target_include_directories(r2rctl_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/r2rctl)
target_link_libraries(r2rctl_core PUBLIC nlohmann_json::nlohmann_json r2r_record_table PRIVATE r2r_warnings)

add_executable(r2rctl r2rctl/main.cpp)
target_link_libraries(r2rctl PRIVATE r2rctl_core r2r_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(r2rctl PRIVATE R2R_VERSION_STRING="${PROJECT_VERSION}")

add_executable(r2r-fake-driver fake_driver/main.cpp fake_driver/fake_driver.cpp)
# Built on libr2r-driver (the protocol) with its test-only hooks (driver/src/test_hooks.h: fault injection).
target_link_libraries(r2r-fake-driver PRIVATE r2r-driver r2rd_protocol r2r::r2r r2r_warnings CLI11::CLI11)
target_include_directories(r2r-fake-driver PRIVATE ${PROJECT_SOURCE_DIR}/driver/src)
target_compile_definitions(r2r-fake-driver PRIVATE R2R_VERSION_STRING="${PROJECT_VERSION}")

# Installed: binaries in bin (r2rd in sbin, it is a system daemon), the shipped configs in the configuration
# directory (<prefix>/etc/r2r, /etc/r2r under /usr; r2rd.yaml is the default --config), the units r2rd.service
# (one relay) and r2rd@.service (one instance per relay, /etc/r2r/<instance>.yaml) in the systemd system unit
# directory, the sysusers entry that creates the r2r user, the daemon's documentation. The units name the
# absolute paths of the prefix installed to, rendered at install time (cmake --install --prefix, cpack).
install(TARGETS r2rd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR} COMPONENT daemon)
install(TARGETS r2rctl r2r-fake-driver RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT daemon)
set(R2R_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE PATH "systemd system unit directory (relative to the prefix)")
set(R2R_SYSUSERS_DIR "lib/sysusers.d" CACHE PATH "sysusers.d directory (relative to the prefix)")
# systemd/r2rd.service and r2rd@.service name the usual paths (/usr/sbin/r2rd, /etc/r2r/...); the installed
# copies name this prefix's (tests/daemon/systemd_test.cpp renders build-tree copies the same way).
set(_r2rd_install_code [==[
  include("@PROJECT_SOURCE_DIR@/cmake/R2RInstallTime.cmake")
  r2r_install_full_dir(_etc "@CMAKE_INSTALL_SYSCONFDIR@")
  r2r_install_full_dir(_sbin "@CMAKE_INSTALL_SBINDIR@")
  r2r_install_full_dir(_doc "@CMAKE_INSTALL_DOCDIR@")
  r2r_install_full_dir(_units "@R2R_SYSTEMD_UNIT_DIR@")
  r2r_install_files("${_etc}/r2r" "@PROJECT_SOURCE_DIR@/configs/r2rd.yaml" "@PROJECT_SOURCE_DIR@/configs/r2rd-dm.yaml")
  foreach(_unit r2rd.service r2rd@.service r2rd.target)
    r2r_install_rendered("@PROJECT_SOURCE_DIR@/systemd/${_unit}" "${_units}" "${_unit}" "@PROJECT_BINARY_DIR@/install-time"
                         "/usr/sbin/r2rd=>${_sbin}/r2rd" "/etc/r2r/=>${_etc}/r2r/"
                         "file:///usr/share/doc/r2r/=>file://${_doc}/")
  endforeach()
]==])
string(CONFIGURE "${_r2rd_install_code}" _r2rd_install_code @ONLY)
install(CODE "${_r2rd_install_code}" COMPONENT daemon)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/r2rd.sysusers DESTINATION ${R2R_SYSUSERS_DIR} RENAME r2rd.conf
  COMPONENT daemon)
# The documentation an operator and a plugin author need, and every config of configs/ as an example (the ones
# README's commands use; /etc/r2r/r2rd.yaml names these paths).
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/daemon.md
  ${PROJECT_SOURCE_DIR}/docs/driver-protocol.md ${PROJECT_SOURCE_DIR}/docs/config.md
  ${PROJECT_SOURCE_DIR}/docs/plugin-guide.md ${PROJECT_SOURCE_DIR}/docs/strategies.md
  ${PROJECT_SOURCE_DIR}/docs/case-study.md ${PROJECT_SOURCE_DIR}/docs/model.md
  DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT daemon)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples COMPONENT daemon
  FILES_MATCHING PATTERN "*.yaml")
